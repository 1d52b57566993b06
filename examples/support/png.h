/* png.h - raster canvas, simple anti-aliased drawing, bitmap text,
 *         colour map and an uncompressed PNG writer.
 *
 * Part of the coaldiff example support code. Self-contained: needs only
 * libc and libm (link with -lm); no POSIX features. C99 and C++11.
 *
 * Coordinates are pixels, origin at the top-left corner, y pointing down.
 * Pixel (i, j) covers [i, i+1) x [j, j+1); its centre is (i+0.5, j+0.5).
 * Colours are 0..255 per channel (values outside are clamped).
 * Everything drawn is clipped to the image.
 *
 *   sup_image sup_image_alloc(int w, int h)        white canvas, .rgb NULL on failure
 *   void sup_image_free(sup_image *img)            free .rgb, zero the struct
 *   void sup_blend(img, x, y, r, g, b, alpha)      blend one pixel, alpha in [0,1]
 *   void sup_fill(img, r, g, b)                    whole image
 *   void sup_rect(img, x0, y0, x1, y1, r, g, b)    filled, integer corners inclusive
 *   void sup_disc(img, cx, cy, radius, r, g, b)    filled disc, anti-aliased edge
 *   void sup_line(img, x0, y0, x1, y1, width, r, g, b)  anti-aliased thick line
 *   void sup_text(img, x, y, scale, s, r, g, b)    5x7 bitmap font, top-left at x,y
 *   int  sup_text_width(s, scale)                  width in pixels (widest line)
 *   int  sup_text_height(s, scale)                 height in pixels (all lines)
 *   void sup_colormap(v, rgb)                      v in [0,1] -> blue..red ("turbo")
 *   void sup_colorbar(img, x0, y0, x1, y1, vmin, vmax, nticks, label)
 *   int  sup_png_write(path, img)                  0, or -1 with errno set
 *   int  sup_png_write_fp(f, img)                  same, to an open binary stream
 *
 * Names ending in '_' are internal.
 */
#ifndef SUP_PNG_H
#define SUP_PNG_H

#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---------------------------------------------------------------- types */

/* An RGB raster: 3*w*h bytes, row-major, rows top to bottom, R,G,B per
 * pixel. The buffer is owned by the caller (sup_image_alloc/sup_image_free
 * are a convenience; any buffer of the right size will do). */
typedef struct {
    int w, h;
    unsigned char *rgb;
} sup_image;

/* Internal: PNG output state (stream, running CRC-32 and Adler-32). */
typedef struct {
    FILE *f;
    uint32_t crc;
    uint32_t adler_a, adler_b;
    int err;
    uint32_t table[256];
} sup_png_out_;

/* ------------------------------------------------------------- helpers */

static inline int sup_clampi_(int v, int lo, int hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

/* Clamp a double (NaN -> lo) and convert it to int safely. */
static inline int sup_dtoi_(double v, int lo, int hi)
{
    if (!(v > lo)) return lo;
    if (v > hi) return hi;
    return (int)v;
}

static inline double sup_clamp01_(double v)
{
    return v > 0.0 ? (v < 1.0 ? v : 1.0) : 0.0;
}

/* ------------------------------------------------------------- canvas */

/* Allocate a w x h white image. On failure (w or h < 1, or out of
 * memory) the returned image has rgb == NULL and w == h == 0. */
static inline sup_image sup_image_alloc(int w, int h)
{
    sup_image img;
    img.w = 0;
    img.h = 0;
    img.rgb = NULL;
    if (w < 1 || h < 1 || (size_t)w > (size_t)-1 / 3 / (size_t)h) return img;
    img.rgb = (unsigned char *)malloc((size_t)w * (size_t)h * 3);
    if (!img.rgb) return img;
    img.w = w;
    img.h = h;
    memset(img.rgb, 255, (size_t)w * (size_t)h * 3);
    return img;
}

static inline void sup_image_free(sup_image *img)
{
    if (!img) return;
    free(img->rgb);
    img->rgb = NULL;
    img->w = img->h = 0;
}

/* Blend colour (r,g,b) into pixel (x,y) with opacity alpha in [0,1]. */
static inline void sup_blend(sup_image *img, int x, int y, int r, int g, int b,
                             double alpha)
{
    unsigned char *p;
    if (x < 0 || y < 0 || x >= img->w || y >= img->h) return;
    alpha = sup_clamp01_(alpha);
    if (alpha <= 0.0) return;
    r = sup_clampi_(r, 0, 255);
    g = sup_clampi_(g, 0, 255);
    b = sup_clampi_(b, 0, 255);
    p = img->rgb + 3 * ((size_t)y * (size_t)img->w + (size_t)x);
    if (alpha >= 1.0) {
        p[0] = (unsigned char)r;
        p[1] = (unsigned char)g;
        p[2] = (unsigned char)b;
    } else {
        p[0] = (unsigned char)(p[0] + (r - p[0]) * alpha + 0.5);
        p[1] = (unsigned char)(p[1] + (g - p[1]) * alpha + 0.5);
        p[2] = (unsigned char)(p[2] + (b - p[2]) * alpha + 0.5);
    }
}

/* Filled rectangle covering pixels min(x0,x1)..max(x0,x1) and
 * min(y0,y1)..max(y0,y1), both ends included (so x0 == x1 gives a
 * one-pixel-wide vertical line). */
static inline void sup_rect(sup_image *img, int x0, int y0, int x1, int y1,
                            int r, int g, int b)
{
    int x, y, t;
    if (x0 > x1) { t = x0; x0 = x1; x1 = t; }
    if (y0 > y1) { t = y0; y0 = y1; y1 = t; }
    if (x1 < 0 || y1 < 0 || x0 >= img->w || y0 >= img->h) return;
    x0 = sup_clampi_(x0, 0, img->w - 1);
    x1 = sup_clampi_(x1, 0, img->w - 1);
    y0 = sup_clampi_(y0, 0, img->h - 1);
    y1 = sup_clampi_(y1, 0, img->h - 1);
    for (y = y0; y <= y1; y++)
        for (x = x0; x <= x1; x++)
            sup_blend(img, x, y, r, g, b, 1.0);
}

/* Whole image in one colour. */
static inline void sup_fill(sup_image *img, int r, int g, int b)
{
    sup_rect(img, 0, 0, img->w - 1, img->h - 1, r, g, b);
}

/* Filled disc centred at (cx, cy) (pixel units, continuous), edge
 * anti-aliased by approximate pixel coverage. Discs smaller than a pixel
 * fade out in proportion to their area instead of vanishing. */
static inline void sup_disc(sup_image *img, double cx, double cy, double radius,
                            int r, int g, int b)
{
    int i, j, i0, i1, j0, j1;
    double fade = 1.0;
    if (!(radius > 0.0) || !isfinite(cx) || !isfinite(cy) || !isfinite(radius))
        return;
    if (radius < 0.5) fade = 3.14159265358979 * radius * radius;
    i0 = sup_dtoi_(floor(cx - radius - 1.0), 0, img->w);
    i1 = sup_dtoi_(ceil(cx + radius + 1.0), 0, img->w);
    j0 = sup_dtoi_(floor(cy - radius - 1.0), 0, img->h);
    j1 = sup_dtoi_(ceil(cy + radius + 1.0), 0, img->h);
    for (j = j0; j < j1; j++) {
        double dy = (j + 0.5) - cy;
        for (i = i0; i < i1; i++) {
            double dx = (i + 0.5) - cx;
            double d = sqrt(dx * dx + dy * dy);
            double a = sup_clamp01_(radius + 0.5 - d) * fade;
            if (a > 0.0) sup_blend(img, i, j, r, g, b, a);
        }
    }
}

/* Line segment of the given width (pixels) with round caps, edge
 * anti-aliased by distance to the segment. Widths below 1 are drawn one
 * pixel wide and proportionally fainter. */
static inline void sup_line(sup_image *img, double x0, double y0, double x1,
                            double y1, double width, int r, int g, int b)
{
    int i, j, i0, i1, j0, j1;
    double hw, fade = 1.0, ex, ey, len2;
    if (!isfinite(x0) || !isfinite(y0) || !isfinite(x1) || !isfinite(y1) ||
        !(width > 0.0) || !isfinite(width))
        return;
    if (width < 1.0) { fade = width; width = 1.0; }
    hw = 0.5 * width;
    ex = x1 - x0;
    ey = y1 - y0;
    len2 = ex * ex + ey * ey;
    i0 = sup_dtoi_(floor((x0 < x1 ? x0 : x1) - hw - 1.0), 0, img->w);
    i1 = sup_dtoi_(ceil((x0 > x1 ? x0 : x1) + hw + 1.0), 0, img->w);
    j0 = sup_dtoi_(floor((y0 < y1 ? y0 : y1) - hw - 1.0), 0, img->h);
    j1 = sup_dtoi_(ceil((y0 > y1 ? y0 : y1) + hw + 1.0), 0, img->h);
    for (j = j0; j < j1; j++) {
        double py = (j + 0.5) - y0;
        for (i = i0; i < i1; i++) {
            double px = (i + 0.5) - x0;
            double t = len2 > 0.0 ? (px * ex + py * ey) / len2 : 0.0;
            double dx, dy, a;
            t = sup_clamp01_(t);
            dx = px - t * ex;
            dy = py - t * ey;
            a = sup_clamp01_(hw + 0.5 - sqrt(dx * dx + dy * dy)) * fade;
            if (a > 0.0) sup_blend(img, i, j, r, g, b, a);
        }
    }
}

/* --------------------------------------------------------------- text */

/* 5x8 font for ASCII 32..126: 5 column bytes per glyph, bit 0 is the top
 * row, bits 0..6 are the 7-row body, bit 7 the descender row. Characters
 * outside 32..126 are drawn as '?'. Advance is 6 columns; a line is 8
 * rows high and lines are 10 rows apart (times scale). */
static inline const unsigned char *sup_glyph_(int c)
{
    static const unsigned char font[95][5] = {
        {0x00, 0x00, 0x00, 0x00, 0x00}, /* ' ' */
        {0x00, 0x00, 0x5F, 0x00, 0x00}, /* '!' */
        {0x00, 0x07, 0x00, 0x07, 0x00}, /* '"' */
        {0x14, 0x7F, 0x14, 0x7F, 0x14}, /* '#' */
        {0x24, 0x2A, 0x7F, 0x2A, 0x12}, /* '$' */
        {0x23, 0x13, 0x08, 0x64, 0x62}, /* '%' */
        {0x36, 0x49, 0x55, 0x22, 0x50}, /* '&' */
        {0x00, 0x00, 0x07, 0x00, 0x00}, /* ''' */
        {0x00, 0x1C, 0x22, 0x41, 0x00}, /* '(' */
        {0x00, 0x41, 0x22, 0x1C, 0x00}, /* ')' */
        {0x14, 0x08, 0x3E, 0x08, 0x14}, /* '*' */
        {0x08, 0x08, 0x3E, 0x08, 0x08}, /* '+' */
        {0x00, 0x80, 0x60, 0x20, 0x00}, /* ',' */
        {0x08, 0x08, 0x08, 0x08, 0x08}, /* '-' */
        {0x00, 0x60, 0x60, 0x00, 0x00}, /* '.' */
        {0x20, 0x10, 0x08, 0x04, 0x02}, /* '/' */
        {0x3E, 0x51, 0x49, 0x45, 0x3E}, /* '0' */
        {0x00, 0x42, 0x7F, 0x40, 0x00}, /* '1' */
        {0x42, 0x61, 0x51, 0x49, 0x46}, /* '2' */
        {0x21, 0x41, 0x45, 0x4B, 0x31}, /* '3' */
        {0x18, 0x14, 0x12, 0x7F, 0x10}, /* '4' */
        {0x27, 0x45, 0x45, 0x45, 0x39}, /* '5' */
        {0x3C, 0x4A, 0x49, 0x49, 0x30}, /* '6' */
        {0x01, 0x71, 0x09, 0x05, 0x03}, /* '7' */
        {0x36, 0x49, 0x49, 0x49, 0x36}, /* '8' */
        {0x06, 0x49, 0x49, 0x29, 0x1E}, /* '9' */
        {0x00, 0x36, 0x36, 0x00, 0x00}, /* ':' */
        {0x00, 0x80, 0x76, 0x36, 0x00}, /* ';' */
        {0x08, 0x14, 0x22, 0x41, 0x00}, /* '<' */
        {0x14, 0x14, 0x14, 0x14, 0x14}, /* '=' */
        {0x00, 0x41, 0x22, 0x14, 0x08}, /* '>' */
        {0x02, 0x01, 0x51, 0x09, 0x06}, /* '?' */
        {0x32, 0x49, 0x79, 0x41, 0x3E}, /* '@' */
        {0x7E, 0x11, 0x11, 0x11, 0x7E}, /* 'A' */
        {0x7F, 0x49, 0x49, 0x49, 0x36}, /* 'B' */
        {0x3E, 0x41, 0x41, 0x41, 0x22}, /* 'C' */
        {0x7F, 0x41, 0x41, 0x22, 0x1C}, /* 'D' */
        {0x7F, 0x49, 0x49, 0x49, 0x41}, /* 'E' */
        {0x7F, 0x09, 0x09, 0x09, 0x01}, /* 'F' */
        {0x3E, 0x41, 0x49, 0x49, 0x7A}, /* 'G' */
        {0x7F, 0x08, 0x08, 0x08, 0x7F}, /* 'H' */
        {0x00, 0x41, 0x7F, 0x41, 0x00}, /* 'I' */
        {0x20, 0x40, 0x41, 0x3F, 0x01}, /* 'J' */
        {0x7F, 0x08, 0x14, 0x22, 0x41}, /* 'K' */
        {0x7F, 0x40, 0x40, 0x40, 0x40}, /* 'L' */
        {0x7F, 0x02, 0x0C, 0x02, 0x7F}, /* 'M' */
        {0x7F, 0x04, 0x08, 0x10, 0x7F}, /* 'N' */
        {0x3E, 0x41, 0x41, 0x41, 0x3E}, /* 'O' */
        {0x7F, 0x09, 0x09, 0x09, 0x06}, /* 'P' */
        {0x3E, 0x41, 0x51, 0x21, 0x5E}, /* 'Q' */
        {0x7F, 0x09, 0x19, 0x29, 0x46}, /* 'R' */
        {0x46, 0x49, 0x49, 0x49, 0x31}, /* 'S' */
        {0x01, 0x01, 0x7F, 0x01, 0x01}, /* 'T' */
        {0x3F, 0x40, 0x40, 0x40, 0x3F}, /* 'U' */
        {0x1F, 0x20, 0x40, 0x20, 0x1F}, /* 'V' */
        {0x3F, 0x40, 0x38, 0x40, 0x3F}, /* 'W' */
        {0x63, 0x14, 0x08, 0x14, 0x63}, /* 'X' */
        {0x07, 0x08, 0x70, 0x08, 0x07}, /* 'Y' */
        {0x61, 0x51, 0x49, 0x45, 0x43}, /* 'Z' */
        {0x00, 0x7F, 0x41, 0x41, 0x00}, /* '[' */
        {0x02, 0x04, 0x08, 0x10, 0x20}, /* '\' */
        {0x00, 0x41, 0x41, 0x7F, 0x00}, /* ']' */
        {0x04, 0x02, 0x01, 0x02, 0x04}, /* '^' */
        {0x80, 0x80, 0x80, 0x80, 0x80}, /* '_' */
        {0x00, 0x01, 0x02, 0x04, 0x00}, /* '`' */
        {0x20, 0x54, 0x54, 0x54, 0x78}, /* 'a' */
        {0x7F, 0x48, 0x44, 0x44, 0x38}, /* 'b' */
        {0x38, 0x44, 0x44, 0x44, 0x20}, /* 'c' */
        {0x38, 0x44, 0x44, 0x48, 0x7F}, /* 'd' */
        {0x38, 0x54, 0x54, 0x54, 0x18}, /* 'e' */
        {0x08, 0x7E, 0x09, 0x01, 0x02}, /* 'f' */
        {0x18, 0xA4, 0xA4, 0xA4, 0x7C}, /* 'g' */
        {0x7F, 0x08, 0x04, 0x04, 0x78}, /* 'h' */
        {0x00, 0x44, 0x7D, 0x40, 0x00}, /* 'i' */
        {0x40, 0x80, 0x84, 0x7D, 0x00}, /* 'j' */
        {0x7F, 0x10, 0x28, 0x44, 0x00}, /* 'k' */
        {0x00, 0x41, 0x7F, 0x40, 0x00}, /* 'l' */
        {0x7C, 0x04, 0x18, 0x04, 0x78}, /* 'm' */
        {0x7C, 0x08, 0x04, 0x04, 0x78}, /* 'n' */
        {0x38, 0x44, 0x44, 0x44, 0x38}, /* 'o' */
        {0xFC, 0x24, 0x24, 0x24, 0x18}, /* 'p' */
        {0x18, 0x24, 0x24, 0x28, 0xFC}, /* 'q' */
        {0x7C, 0x08, 0x04, 0x04, 0x08}, /* 'r' */
        {0x48, 0x54, 0x54, 0x54, 0x20}, /* 's' */
        {0x04, 0x3F, 0x44, 0x40, 0x20}, /* 't' */
        {0x3C, 0x40, 0x40, 0x20, 0x7C}, /* 'u' */
        {0x1C, 0x20, 0x40, 0x20, 0x1C}, /* 'v' */
        {0x3C, 0x40, 0x30, 0x40, 0x3C}, /* 'w' */
        {0x44, 0x28, 0x10, 0x28, 0x44}, /* 'x' */
        {0x1C, 0xA0, 0xA0, 0xA0, 0x7C}, /* 'y' */
        {0x44, 0x64, 0x54, 0x4C, 0x44}, /* 'z' */
        {0x00, 0x08, 0x36, 0x41, 0x00}, /* '{' */
        {0x00, 0x00, 0x7F, 0x00, 0x00}, /* '|' */
        {0x00, 0x41, 0x36, 0x08, 0x00}, /* '}' */
        {0x08, 0x04, 0x08, 0x10, 0x08}, /* '~' */
    };
    if (c < 32 || c > 126) c = '?';
    return font[c - 32];
}

/* Draw s with its top-left corner at (x, y); each font pixel becomes a
 * scale x scale block (scale < 1 is taken as 1). '\n' starts a new line
 * 10*scale pixels lower. */
static inline void sup_text(sup_image *img, int x, int y, int scale,
                            const char *s, int r, int g, int b)
{
    int cx = x, col, row;
    if (!s) return;
    if (scale < 1) scale = 1;
    for (; *s; s++) {
        const unsigned char *gl;
        if (*s == '\n') {
            cx = x;
            y += 10 * scale;
            continue;
        }
        gl = sup_glyph_((unsigned char)*s);
        for (col = 0; col < 5; col++)
            for (row = 0; row < 8; row++)
                if (gl[col] & (1u << row))
                    sup_rect(img, cx + col * scale, y + row * scale,
                             cx + (col + 1) * scale - 1,
                             y + (row + 1) * scale - 1, r, g, b);
        cx += 6 * scale;
    }
}

/* Width in pixels of the widest line of s as drawn by sup_text. */
static inline int sup_text_width(const char *s, int scale)
{
    int n = 0, best = 0;
    if (!s) return 0;
    if (scale < 1) scale = 1;
    for (;; s++) {
        if (*s == '\n' || *s == '\0') {
            if (n > best) best = n;
            n = 0;
            if (*s == '\0') break;
        } else {
            n++;
        }
    }
    return best > 0 ? (6 * best - 1) * scale : 0;
}

/* Height in pixels of s as drawn by sup_text (8*scale for one line). */
static inline int sup_text_height(const char *s, int scale)
{
    int lines = 1;
    if (!s || !*s) return 0;
    if (scale < 1) scale = 1;
    for (; *s; s++)
        if (*s == '\n') lines++;
    return (10 * (lines - 1) + 8) * scale;
}

/* ---------------------------------------------------------- colour map */

/* Map v in [0,1] (clamped) to a colour: dark blue (low) through cyan,
 * green, yellow, orange to dark red (high). This is Google's "Turbo"
 * rainbow (Mikhailov 2019, Apache-2.0), sampled at 33 points and
 * interpolated linearly (max error < 2/255). NaN maps to mid grey. */
static inline void sup_colormap(double v, unsigned char rgb[3])
{
    static const unsigned char t[33][3] = {
        { 48, 18, 59},{ 57, 42,115},{ 64, 64,161},{ 68, 86,199},{ 70,107,227},
        { 70,127,246},{ 66,147,255},{ 55,167,250},{ 41,187,236},{ 29,205,216},
        { 24,220,195},{ 30,232,176},{ 49,242,153},{ 76,249,126},{107,253,100},
        {138,255, 77},{163,253, 60},{184,247, 53},{204,237, 52},{222,224, 55},
        {237,208, 58},{248,192, 58},{253,174, 53},{254,152, 44},{251,128, 34},
        {245,104, 23},{236, 82, 15},{224, 64,  9},{210, 49,  5},{192, 35,  2},
        {172, 23,  1},{149, 13,  1},{122,  4,  3},
    };
    double p, f;
    int i, k;
    if (isnan(v)) {
        rgb[0] = rgb[1] = rgb[2] = 128;
        return;
    }
    p = sup_clamp01_(v) * 32.0;
    i = (int)p;
    if (i > 31) i = 31;
    f = p - i;
    for (k = 0; k < 3; k++)
        rgb[k] = (unsigned char)(t[i][k] + (t[i + 1][k] - t[i][k]) * f + 0.5);
}

/* Vertical colour bar filling the rectangle (x0,y0)-(x1,y1) (corners
 * inclusive) with vmax at the top and vmin at the bottom, a black frame,
 * nticks evenly spaced ticks (both ends included; nticks < 2 means 2)
 * labelled with "%.3g" to the right of x1, and label (may be NULL)
 * centred above the bar. The text scale is chosen from the image height
 * (1 below 600 px, 2 below 900 px, ...). Leave room: 4*scale + the
 * widest tick label (6*scale per character) to the right of the bar, and
 * 14*scale above it for the label. */
static inline void sup_colorbar(sup_image *img, int x0, int y0, int x1, int y1,
                                double vmin, double vmax, int nticks,
                                const char *label)
{
    int y, k, t, sc, tl;
    unsigned char c[3];
    char buf[32];
    if (x0 > x1) { t = x0; x0 = x1; x1 = t; }
    if (y0 > y1) { t = y0; y0 = y1; y1 = t; }
    sc = sup_clampi_(img->h / 300, 1, 4);
    tl = sup_clampi_((x1 - x0) / 4, 1, 4 * sc); /* tick length */
    for (y = y0; y <= y1; y++) {
        double v = (y1 > y0) ? (double)(y1 - y) / (y1 - y0) : 0.5;
        sup_colormap(v, c);
        sup_rect(img, x0, y, x1, y, c[0], c[1], c[2]);
    }
    sup_rect(img, x0, y0, x1, y0, 0, 0, 0);
    sup_rect(img, x0, y1, x1, y1, 0, 0, 0);
    sup_rect(img, x0, y0, x0, y1, 0, 0, 0);
    sup_rect(img, x1, y0, x1, y1, 0, 0, 0);
    if (nticks < 2) nticks = 2;
    for (k = 0; k < nticks; k++) {
        double f = (double)k / (nticks - 1);
        double v = vmin + (vmax - vmin) * f;
        int ty = (int)floor(y1 - f * (y1 - y0) + 0.5);
        int ya;
        if (fabs(v) < 1e-12 * (fabs(vmin) + fabs(vmax))) v = 0.0; /* no -0 */
        snprintf(buf, sizeof buf, "%.3g", v);
        /* ticks inside the bar on both edges, so that they cannot be
         * mistaken for a minus sign of the label */
        ya = ty - sc / 2;
        if (ya + sc - 1 > y1) ya = y1 - sc + 1;
        if (ya < y0) ya = y0;
        sup_rect(img, x0, ya, x0 + tl, ya + sc - 1, 0, 0, 0);
        sup_rect(img, x1 - tl, ya, x1, ya + sc - 1, 0, 0, 0);
        sup_text(img, x1 + 4 * sc, ty - (7 * sc) / 2, sc, buf, 0, 0, 0);
    }
    if (label && *label) {
        int tw = sup_text_width(label, sc);
        int tx = (x0 + x1) / 2 - tw / 2;
        int ty = y0 - 14 * sc;
        if (tx + tw > img->w - 2) tx = img->w - 2 - tw;
        if (tx < 2) tx = 2;
        if (ty < 2) ty = 2;
        sup_text(img, tx, ty, sc, label, 0, 0, 0);
    }
}

/* ----------------------------------------------------------- PNG writer */

static inline void sup_png_be32_(unsigned char *b, uint32_t v)
{
    b[0] = (unsigned char)(v >> 24);
    b[1] = (unsigned char)(v >> 16);
    b[2] = (unsigned char)(v >> 8);
    b[3] = (unsigned char)v;
}

/* Write n bytes, adding them to the running chunk CRC. */
static inline void sup_png_put_(sup_png_out_ *o, const unsigned char *b, size_t n)
{
    size_t i;
    uint32_t c = o->crc;
    for (i = 0; i < n; i++) c = o->table[(c ^ b[i]) & 0xFFu] ^ (c >> 8);
    o->crc = c;
    if (!o->err && n > 0 && fwrite(b, 1, n, o->f) != n) o->err = 1;
}

/* Same, and also add them to the zlib Adler-32. */
static inline void sup_png_put_adler_(sup_png_out_ *o, const unsigned char *b,
                                      size_t n)
{
    size_t i = 0;
    sup_png_put_(o, b, n);
    while (i < n) {
        size_t end = i + 5552 < n ? i + 5552 : n; /* no uint32 overflow */
        for (; i < end; i++) {
            o->adler_a += b[i];
            o->adler_b += o->adler_a;
        }
        o->adler_a %= 65521u;
        o->adler_b %= 65521u;
    }
}

static inline void sup_png_chunk_begin_(sup_png_out_ *o, const char *type,
                                        uint32_t len)
{
    unsigned char b[4];
    sup_png_be32_(b, len);
    sup_png_put_(o, b, 4);
    o->crc = 0xFFFFFFFFu;
    sup_png_put_(o, (const unsigned char *)type, 4);
}

static inline void sup_png_chunk_end_(sup_png_out_ *o)
{
    unsigned char b[4];
    sup_png_be32_(b, o->crc ^ 0xFFFFFFFFu);
    sup_png_put_(o, b, 4);
}

/* Write img as an 8-bit RGB PNG to the binary stream f (not closed).
 * The image data is a zlib stream of stored (uncompressed) deflate
 * blocks, one block of at most 65535 bytes per IDAT chunk.
 * Returns 0, or -1 with errno set (EINVAL for a bad image). */
static inline int sup_png_write_fp(FILE *f, const sup_image *img)
{
    static const unsigned char sig[8] = {137, 80, 78, 71, 13, 10, 26, 10};
    static const unsigned char zero = 0;
    sup_png_out_ o;
    unsigned char b[16];
    uint64_t rowlen, total, done;
    size_t row, col; /* position in the filtered stream; col 0 = filter byte */
    uint32_t k;
    int j;

    if (!f || !img || !img->rgb || img->w < 1 || img->h < 1 ||
        (uint64_t)img->w * 3 + 1 > 0x7FFFFFFFu) {
        errno = EINVAL;
        return -1;
    }
    o.f = f;
    o.err = 0;
    o.crc = 0;
    o.adler_a = 1;
    o.adler_b = 0;
    for (k = 0; k < 256; k++) {
        uint32_t c = k;
        for (j = 0; j < 8; j++) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
        o.table[k] = c;
    }

    if (fwrite(sig, 1, 8, f) != 8) return -1;

    sup_png_chunk_begin_(&o, "IHDR", 13);
    sup_png_be32_(b, (uint32_t)img->w);
    sup_png_be32_(b + 4, (uint32_t)img->h);
    b[8] = 8;  /* bit depth */
    b[9] = 2;  /* colour type: RGB */
    b[10] = 0; /* deflate */
    b[11] = 0; /* adaptive filtering (we use filter 0 on every row) */
    b[12] = 0; /* no interlace */
    sup_png_put_(&o, b, 13);
    sup_png_chunk_end_(&o);

    rowlen = (uint64_t)img->w * 3 + 1;
    total = rowlen * (uint64_t)img->h;
    done = 0;
    row = 0;
    col = 0;
    while (done < total && !o.err) {
        uint32_t blen = (uint32_t)(total - done < 65535u ? total - done : 65535u);
        int first = (done == 0), last = (done + blen == total);
        uint32_t left = blen;
        sup_png_chunk_begin_(&o, "IDAT",
                             (first ? 2u : 0u) + 5u + blen + (last ? 4u : 0u));
        if (first) {
            b[0] = 0x78; /* deflate, 32K window */
            b[1] = 0x01; /* no dictionary, check bits: 0x7801 % 31 == 0 */
            sup_png_put_(&o, b, 2);
        }
        b[0] = (unsigned char)(last ? 1 : 0); /* BFINAL, BTYPE = 00 stored */
        b[1] = (unsigned char)(blen & 0xFFu);
        b[2] = (unsigned char)(blen >> 8);
        b[3] = (unsigned char)(~blen & 0xFFu);
        b[4] = (unsigned char)((~blen >> 8) & 0xFFu);
        sup_png_put_(&o, b, 5);
        while (left > 0) {
            if (col == 0) {
                sup_png_put_adler_(&o, &zero, 1); /* filter type 0: none */
                col = 1;
                left--;
            } else {
                size_t avail = (size_t)rowlen - col;
                size_t n = avail < left ? avail : left;
                sup_png_put_adler_(&o,
                                   img->rgb + row * (size_t)(rowlen - 1) + (col - 1),
                                   n);
                col += n;
                left -= (uint32_t)n;
                if (col == (size_t)rowlen) {
                    col = 0;
                    row++;
                }
            }
        }
        done += blen;
        if (last) {
            sup_png_be32_(b, (o.adler_b << 16) | o.adler_a);
            sup_png_put_(&o, b, 4);
        }
        sup_png_chunk_end_(&o);
    }

    sup_png_chunk_begin_(&o, "IEND", 0);
    sup_png_chunk_end_(&o);
    if (o.err) {
        if (errno == 0) errno = EIO;
        return -1;
    }
    return 0;
}

/* Write img to the file path (created or truncated). On failure returns
 * -1 with errno describing the problem and removes the partial file. */
static inline int sup_png_write(const char *path, const sup_image *img)
{
    FILE *f;
    int rc, saved;
    if (!path || !img || !img->rgb || img->w < 1 || img->h < 1) {
        errno = EINVAL;
        return -1;
    }
    f = fopen(path, "wb");
    if (!f) return -1;
    errno = 0;
    rc = sup_png_write_fp(f, img);
    saved = errno;
    if (fclose(f) != 0 && rc == 0) {
        rc = -1;
        saved = errno ? errno : EIO;
    }
    if (rc != 0) {
        remove(path);
        errno = saved ? saved : EIO;
    }
    return rc;
}

#endif /* SUP_PNG_H */
