/*
 * Single-image calibration from C: predict the camera of an 8-bit binary PPM (P6) or PGM
 * (P5) photo with the network built into the library (or a model file), refine it with
 * the photo's straight lines, and print it (with how the refinement went).
 *
 *   calibrate IMAGE.ppm [MODEL.onnx]
 *
 * Build (the estimator needs the `onnx` feature, whose flags define BC_FEATURE_ONNX):
 *   BC_FEATURES=onnx bash ffi/install.sh ~/.local && export PKG_CONFIG_PATH=~/.local/lib/pkgconfig
 *   cc -std=c11 examples/c/calibrate.c $(pkg-config --cflags --libs brown-conrady-static) \
 *      -lm -o calibrate
 */
#include <stdio.h>
#include <stdlib.h>

#include "brown_conrady.h"
#include "netpbm.h"

int main(int argc, char **argv) {
    if (argc != 2 && argc != 3) {
        fprintf(stderr, "usage: %s IMAGE.ppm [MODEL.onnx]\n", argv[0]);
        return 2;
    }
    unsigned w = 0, h = 0, channels = 0;
    unsigned char *pixels = netpbm_read(argv[1], &w, &h, &channels);
    if (!pixels) return 1;

    bc_estimator *est = NULL;
    bc_status s = bc_estimator_new(argc == 3 ? argv[2] : NULL, &est);
    if (s != BC_OK) {
        fprintf(stderr, "bc_estimator_new: %s (%s)\n", bc_status_string(s), bc_last_error_message());
        free(pixels);
        return 1;
    }
    bc_camera cam;
    bc_refine_report report;
    s = bc_estimator_estimate_refined_u8(est, pixels, w, h, (size_t)w * channels, channels, NULL, &cam,
                                         &report);
    if (s != BC_OK) {
        fprintf(stderr, "bc_estimator_estimate_refined_u8: %s (%s)\n", bc_status_string(s),
                bc_last_error_message());
        bc_estimator_free(est);
        free(pixels);
        return 1;
    }
    double hfov = 0.0;
    bc_camera_hfov(&cam, w, &hfov);
    printf("{\"width\": %u, \"height\": %u, \"hfov_deg\": %.6f, \"fx\": %.6f, \"fy\": %.6f, \"cx\": %.6f, "
           "\"cy\": %.6f, \"k1\": %.9g, \"k2\": %.9g, \"k3\": %.9g, \"p1\": %.9g, \"p2\": %.9g, "
           "\"refined\": %s, \"refine_confidence\": %.6f, \"line_segments\": %u, \"line_points\": %u}\n",
           w, h, hfov, cam.fx, cam.fy, cam.cx, cam.cy, cam.k1, cam.k2, cam.k3, cam.p1, cam.p2,
           report.outcome == BC_REFINE_APPLIED ? "true" : "false", report.confidence, report.lines,
           report.points);
    bc_estimator_free(est);
    free(pixels);
    return 0;
}
