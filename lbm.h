/* lbm.h - D2Q9 lattice Boltzmann gas for coaldiff, header-only C99.

   STATUS: NOT WRITTEN YET. This header holds no solver: it declares only its
   version and its status codes, so that host code can already include it.
   Nothing here advances a fluid.

   WHAT IT WILL MODEL
   The gas released from breaking coal as a weakly compressible fluid on a
   D2Q9 lattice (Krueger et al., The Lattice Boltzmann Method, 2017, naming
   f_i, f_i^eq, tau, omega, c_s^2 as there): a fused stream-and-collide step on
   caller-owned struct-of-arrays grids (one array per direction and a cell-type
   array); BGK and a more robust collision operator for low viscosity; Guo's
   body force; half-way bounce-back walls, moving walls, Zou-He velocity and
   pressure boundaries, periodic sides and an open outflow that counts the
   gas leaving; porous cells; the partially saturated (Noble-Torczynski)
   immersed moving boundary taking plain particle arrays (x, y, r, velocity)
   and returning forces and torques; mass sources; unit conversion helpers.
   It will not include dem.h or coaldiff.h.

   CONFIGURATION (define before including)
     LBM_REAL   floating type of the populations (default double)
     LBM_FN     function attributes (default static inline)

   LICENCE: MIT (see coaldiff.h for the full text).
*/
#ifndef LBM_H
#define LBM_H

#define LBM_VERSION_MAJOR 0
#define LBM_VERSION_MINOR 0

#ifndef LBM_REAL
#define LBM_REAL double
#endif
#ifndef LBM_FN
#define LBM_FN static inline
#endif

typedef LBM_REAL lbm_real;

#define LBM__STATUS_LIST(X) \
    X(LBM_OK, 0, "ok")      \
    X(LBM_ERR_NOT_IMPLEMENTED, -1, "lbm.h has no solver yet")

enum {
#define LBM__ENUM(name, value, text) name = value,
    LBM__STATUS_LIST(LBM__ENUM)
#undef LBM__ENUM
    LBM__STATUS_END
};

LBM_FN const char *lbm_status_message(int status) {
    switch (status) {
#define LBM__CASE(name, value, text) case value: return #name ": " text;
        LBM__STATUS_LIST(LBM__CASE)
#undef LBM__CASE
    default: return "unknown lbm status";
    }
}

#endif /* LBM_H */
