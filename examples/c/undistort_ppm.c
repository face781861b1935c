/*
 * Undistort a photo from C: read a binary PPM (P6, RGB) or PGM (P5, gray) 8-bit image,
 * build the undistortion map of a Brown-Conrady camera with the optimal new camera
 * (alpha 0: no black pixels), remap, and write the same format.
 *
 *   undistort_ppm IN.ppm OUT.ppm [hfov_deg k1 k2 k3 p1 p2]      (defaults: 90 -0.2 0.05 0 0 0)
 *
 * Build:
 *   bash ffi/install.sh ~/.local && export PKG_CONFIG_PATH=~/.local/lib/pkgconfig
 *   cc -std=c11 examples/c/undistort_ppm.c $(pkg-config --cflags --libs brown-conrady-static) \
 *      -lm -o undistort_ppm
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "brown_conrady.h"
#include "netpbm.h"

static int fail(const char *what, bc_status status) {
    fprintf(stderr, "%s: %s (%s)\n", what, bc_status_string(status), bc_last_error_message());
    return 1;
}

int main(int argc, char **argv) {
    if (argc != 3 && argc != 9) {
        fprintf(stderr, "usage: %s IN.ppm OUT.ppm [hfov_deg k1 k2 k3 p1 p2]\n", argv[0]);
        return 2;
    }
    double p[6] = {90.0, -0.2, 0.05, 0.0, 0.0, 0.0};
    for (int i = 0; argc == 9 && i < 6; ++i) p[i] = atof(argv[3 + i]);

    unsigned w = 0, h = 0, channels = 0;
    unsigned char *src = netpbm_read(argv[1], &w, &h, &channels);
    if (!src) return 1;
    const char *magic = channels == 3 ? "P6" : "P5";
    const size_t n = (size_t)w * h, bytes = n * channels;
    unsigned char *dst = malloc(bytes);
    float *map_x = malloc(n * sizeof *map_x), *map_y = malloc(n * sizeof *map_y);
    if (!dst || !map_x || !map_y) {
        fprintf(stderr, "out of memory\n");
        return 1;
    }

    bc_camera cam, new_cam;
    bc_status s = bc_camera_from_hfov(p[0], w, h, (w - 1) / 2.0, (h - 1) / 2.0, &cam);
    if (s != BC_OK) return fail("bc_camera_from_hfov", s);
    cam.k1 = p[1], cam.k2 = p[2], cam.k3 = p[3], cam.p1 = p[4], cam.p2 = p[5];
    bc_roi roi;
    if ((s = bc_optimal_new_camera(&cam, w, h, 0.0, w, h, &new_cam, &roi)) != BC_OK) return fail("bc_optimal_new_camera", s);
    if ((s = bc_undistort_map_f32(&cam, &new_cam, w, h, map_x, map_y, n)) != BC_OK) return fail("bc_undistort_map_f32", s);
    if ((s = bc_remap_u8(src, w, h, (size_t)w * channels, channels, map_x, map_y, dst, w, h, (size_t)w * channels)) != BC_OK)
        return fail("bc_remap_u8", s);

    FILE *out = fopen(argv[2], "wb");
    if (!out || fprintf(out, "%s\n%u %u\n255\n", magic, w, h) < 0 || fwrite(dst, 1, bytes, out) != bytes) {
        perror(argv[2]);
        return 1;
    }
    fclose(out);
    printf("undistorted %ux%u (%u channel%s): fx %.2f -> %.2f, valid region %ux%u at (%u, %u)\n", w, h, channels,
           channels == 1 ? "" : "s", cam.fx, new_cam.fx, roi.width, roi.height, roi.x, roi.y);
    free(src), free(dst), free(map_x), free(map_y);
    return 0;
}
