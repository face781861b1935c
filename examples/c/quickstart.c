/*
 * brown-conrady from C: build a camera, sample a distortion like the paper, look at its
 * valid domain and ranges, and send a few points through the model and back.
 *
 *   bash ffi/install.sh ~/.local && export PKG_CONFIG_PATH=~/.local/lib/pkgconfig
 *   cc -std=c11 examples/c/quickstart.c $(pkg-config --cflags --libs brown-conrady-static) \
 *      -lm -o quickstart && ./quickstart
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "brown_conrady.h"

static void check(bc_status status, const char *what) {
    if (status != BC_OK) {
        fprintf(stderr, "%s failed: %s (%s)\n", what, bc_status_string(status), bc_last_error_message());
        exit(1);
    }
}

int main(void) {
    const uint32_t width = 1920, height = 1080;
    bc_camera cam;
    check(bc_camera_from_hfov(90.0, width, height, 959.5, 539.5, &cam), "bc_camera_from_hfov");
    check(bc_sample_distortion(&cam, width, height, 40.0, 42), "bc_sample_distortion");
    printf("camera: fx=%.3f fy=%.3f cx=%.1f cy=%.1f\n", cam.fx, cam.fy, cam.cx, cam.cy);
    printf("coefficients: k1=%.6f k2=%.6f k3=%.6f p1=%.6f p2=%.6f\n", cam.k1, cam.k2, cam.k3, cam.p1, cam.p2);

    double r_max;
    check(bc_fold_radius(&cam, &r_max), "bc_fold_radius");
    printf("fold radius: %g (normalized)\n", r_max);

    static const char *names[] = {"k1", "k2", "k3", "p1", "p2"};
    for (int c = BC_K1; c <= BC_P2; ++c) {
        double lo, hi;
        check(bc_coefficient_interval(&cam, width, height, (bc_coefficient)c, 40.0, &lo, &hi),
              "bc_coefficient_interval");
        printf("range of %s for a 40 px budget at (0, 0): [%.6g, %.6g]\n", names[c], lo, hi);
    }

    double ideal[] = {0.0, 0.0, 959.5, 539.5, 1919.0, 1079.0, 100.0, 900.0};
    const size_t n = sizeof ideal / sizeof ideal[0] / 2;
    double distorted[8], back[8];
    check(bc_distort_points(&cam, ideal, distorted, n), "bc_distort_points");
    check(bc_undistort_points(&cam, distorted, back, n), "bc_undistort_points");
    double worst = 0.0;
    for (size_t i = 0; i < n; ++i) {
        double err = hypot(back[2 * i] - ideal[2 * i], back[2 * i + 1] - ideal[2 * i + 1]);
        worst = err > worst ? err : worst;
        printf("(%7.1f, %7.1f) -> distorted (%9.3f, %9.3f) -> back (%7.1f, %7.1f)\n", ideal[2 * i],
               ideal[2 * i + 1], distorted[2 * i], distorted[2 * i + 1], back[2 * i], back[2 * i + 1]);
    }
    printf("round-trip error: %.3g px\n", worst);
    return worst < 1e-6 ? 0 : 1;
}
