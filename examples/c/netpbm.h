/*
 * A minimal reader for 8-bit binary PPM (P6, RGB) and PGM (P5, gray) files, shared by the
 * C examples.
 */
#ifndef BC_EXAMPLES_NETPBM_H
#define BC_EXAMPLES_NETPBM_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Reads a P5/P6 header's next number, skipping whitespace and comments. */
static int netpbm_number(FILE *f, unsigned *out) {
    int c;
    do {
        c = fgetc(f);
        if (c == '#')
            while (c != '\n' && c != EOF) c = fgetc(f);
    } while (c == ' ' || c == '\t' || c == '\n' || c == '\r');
    if (c < '0' || c > '9') return 0;
    unsigned v = 0;
    while (c >= '0' && c <= '9') {
        if (v > 100000000u) return 0;
        v = v * 10 + (unsigned)(c - '0');
        c = fgetc(f);
    }
    *out = v;
    return 1; /* the single whitespace after the number is consumed */
}

/* The pixels of `path` (malloc'ed, rows packed), its size and channel count (1 or 3), or
 * NULL after printing why. */
static unsigned char *netpbm_read(const char *path, unsigned *w, unsigned *h, unsigned *channels) {
    FILE *in = fopen(path, "rb");
    if (!in) {
        perror(path);
        return NULL;
    }
    char magic[3] = {0};
    unsigned maxval = 0;
    if (fread(magic, 1, 2, in) != 2 || (strcmp(magic, "P6") && strcmp(magic, "P5")) || !netpbm_number(in, w) ||
        !netpbm_number(in, h) || !netpbm_number(in, &maxval) || maxval != 255 || *w == 0 || *h == 0) {
        fprintf(stderr, "%s: not an 8-bit binary PPM (P6) or PGM (P5)\n", path);
        fclose(in);
        return NULL;
    }
    *channels = magic[1] == '6' ? 3 : 1;
    const size_t bytes = (size_t)*w * *h * *channels;
    unsigned char *pixels = malloc(bytes);
    if (!pixels || fread(pixels, 1, bytes, in) != bytes) {
        fprintf(stderr, "%s: truncated image or out of memory\n", path);
        free(pixels);
        fclose(in);
        return NULL;
    }
    fclose(in);
    return pixels;
}

#endif
