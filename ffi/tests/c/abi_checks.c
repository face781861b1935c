/*
 * Checks of the C ABI from C itself: every bad input gives its status, outputs stay
 * untouched on failure, aliasing works. Run by ffi/tests/c_programs.rs, also under
 * AddressSanitizer/UBSan and valgrind. Prints "N passed, M failed" and exits non-zero on
 * any failure.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "brown_conrady.h"

#include "expect.h"

#define EXPECT_STATUS(call, status) EXPECT((call) == (status))

static bc_camera barrel(void) {
    bc_camera cam = {.fx = 500, .fy = 500, .cx = 320, .cy = 240, .k1 = -0.4};
    return cam;
}

static void camera_construction(void) {
    bc_camera cam, untouched = {.fx = 123};
    EXPECT_STATUS(bc_camera_from_hfov(60.0, 640, 480, 319.5, 239.5, &cam), BC_OK);
    EXPECT(fabs(cam.fx - 320.0 / tan(M_PI / 6.0)) < 1e-9 && cam.fx == cam.fy && cam.k1 == 0.0);
    double hfov;
    EXPECT_STATUS(bc_camera_hfov(&cam, 640, &hfov), BC_OK);
    EXPECT(fabs(hfov - 60.0) < 1e-9);

    bc_camera out = untouched;
    EXPECT_STATUS(bc_camera_from_hfov(0.0, 640, 480, 0, 0, &out), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_camera_from_hfov(180.0, 640, 480, 0, 0, &out), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_camera_from_hfov(-10.0, 640, 480, 0, 0, &out), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_camera_from_hfov(NAN, 640, 480, 0, 0, &out), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_camera_from_hfov(60.0, 0, 480, 0, 0, &out), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_camera_from_hfov(60.0, 640, 0, 0, 0, &out), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_camera_from_hfov(60.0, 640, 480, INFINITY, 0, &out), BC_INVALID_ARGUMENT);
    EXPECT(memcmp(&out, &untouched, sizeof out) == 0);
    EXPECT_STATUS(bc_camera_from_hfov(60.0, 640, 480, 0, 0, NULL), BC_NULL_POINTER);
    EXPECT(strstr(bc_last_error_message(), "out") != NULL);

    bc_camera bad = barrel();
    bad.fx = 0.0;
    EXPECT_STATUS(bc_camera_validate(&bad), BC_INVALID_ARGUMENT);
    EXPECT(strstr(bc_last_error_message(), "fx") != NULL);
    bad.fx = -5.0;
    EXPECT_STATUS(bc_camera_validate(&bad), BC_INVALID_ARGUMENT);
    bad = barrel();
    bad.k2 = NAN;
    EXPECT_STATUS(bc_camera_validate(&bad), BC_INVALID_ARGUMENT);
    EXPECT(strstr(bc_last_error_message(), "k2") != NULL);
    bad = barrel();
    bad.p1 = -INFINITY;
    EXPECT_STATUS(bc_camera_validate(&bad), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_camera_validate(NULL), BC_NULL_POINTER);
    bc_camera good = barrel();
    EXPECT_STATUS(bc_camera_validate(&good), BC_OK);
    EXPECT(strcmp(bc_status_string(BC_OUT_OF_DOMAIN), bc_status_string(BC_NOT_CONVERGED)) != 0);
    EXPECT(strcmp(bc_status_string((bc_status)999), "unknown status") == 0);

    /* OpenCV's K and D (k1, k2, p1, p2, k3) into a bc_camera (k1, k2, k3, p1, p2) and back. */
    const double K[9] = {500.0, 0.0, 320.5, 0.0, 505.0, 240.25, 0.0, 0.0, 1.0};
    const double D[8] = {-0.2, 0.05, 0.001, -0.002, 0.01, 0.0, 0.0, 0.0};
    bc_camera cv_cam;
    EXPECT_STATUS(bc_camera_from_opencv(K, D, 5, &cv_cam), BC_OK);
    EXPECT(cv_cam.k3 == 0.01 && cv_cam.p1 == 0.001 && cv_cam.p2 == -0.002 && cv_cam.fy == 505.0);
    EXPECT_STATUS(bc_camera_from_opencv(K, D, 8, &cv_cam), BC_OK);
    EXPECT_STATUS(bc_camera_from_opencv(K, NULL, 0, &cv_cam), BC_OK);
    EXPECT(cv_cam.k1 == 0.0);
    const double rational[8] = {-0.2, 0.05, 0.0, 0.0, 0.0, 0.3, 0.0, 0.0};
    EXPECT_STATUS(bc_camera_from_opencv(K, rational, 8, &cv_cam), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_camera_from_opencv(K, D, 6, &cv_cam), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_camera_from_opencv(NULL, D, 5, &cv_cam), BC_NULL_POINTER);
    EXPECT_STATUS(bc_camera_from_opencv(K, NULL, 5, &cv_cam), BC_NULL_POINTER);
    double K2[9], D2[5];
    EXPECT_STATUS(bc_camera_from_opencv(K, D, 5, &cv_cam), BC_OK);
    EXPECT_STATUS(bc_camera_to_opencv(&cv_cam, K2, D2), BC_OK);
    EXPECT(memcmp(K2, K, sizeof K2) == 0 && memcmp(D2, D, sizeof D2) == 0);
    EXPECT_STATUS(bc_camera_to_opencv(&cv_cam, NULL, D2), BC_NULL_POINTER);

    /* The library and the header are the same version. */
    char header_version[32];
    snprintf(header_version, sizeof header_version, "%d.%d.%d", BC_VERSION_MAJOR, BC_VERSION_MINOR,
             BC_VERSION_PATCH);
    EXPECT(strcmp(bc_version(), header_version) == 0);
}

static void points(void) {
    bc_camera cam = barrel();
    double in[] = {100.0, 50.0, 320.0, 240.0, 600.0, 400.0};
    double mid[6], out[6];
    EXPECT_STATUS(bc_distort_points(&cam, in, mid, 3), BC_OK);
    EXPECT_STATUS(bc_undistort_points(&cam, mid, out, 3), BC_OK);
    for (int i = 0; i < 6; ++i) EXPECT(fabs(out[i] - in[i]) < 1e-9);

    /* In place. */
    double same[6];
    memcpy(same, in, sizeof same);
    EXPECT_STATUS(bc_distort_points(&cam, same, same, 3), BC_OK);
    EXPECT(memcmp(same, mid, sizeof same) == 0);
    EXPECT_STATUS(bc_undistort_points(&cam, same, same, 3), BC_OK);
    for (int i = 0; i < 6; ++i) EXPECT(fabs(same[i] - in[i]) < 1e-9);

    /* Partial overlap is refused. */
    double overlap[8] = {1, 2, 3, 4, 5, 6, 7, 8};
    EXPECT_STATUS(bc_distort_points(&cam, overlap, overlap + 2, 3), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_undistort_points(&cam, overlap + 2, overlap, 3), BC_INVALID_ARGUMENT);

    /* n = 0 is a no-op, NULL point buffers allowed then; a NULL camera is not. */
    EXPECT_STATUS(bc_distort_points(&cam, NULL, NULL, 0), BC_OK);
    EXPECT_STATUS(bc_undistort_points(&cam, NULL, NULL, 0), BC_OK);
    EXPECT_STATUS(bc_distort_points(NULL, in, out, 3), BC_NULL_POINTER);
    EXPECT_STATUS(bc_distort_points(&cam, NULL, out, 3), BC_NULL_POINTER);
    EXPECT_STATUS(bc_undistort_points(&cam, in, NULL, 3), BC_NULL_POINTER);

    /* Misaligned buffers are refused, not read. */
    unsigned char raw[64] __attribute__((aligned(16)));
    EXPECT_STATUS(bc_distort_points(&cam, (const double *)(raw + 1), out, 1), BC_INVALID_ARGUMENT);

    /* A point beyond the fold: NaN there, the others still written. */
    double far[] = {100.0, 50.0, 5000.0, 240.0, NAN, 1.0};
    double res[6] = {0};
    EXPECT_STATUS(bc_undistort_points(&cam, mid, res, 1), BC_OK);
    EXPECT_STATUS(bc_undistort_points(&cam, far, res, 2), BC_OUT_OF_DOMAIN);
    EXPECT(!isnan(res[0]) && !isnan(res[1]) && isnan(res[2]) && isnan(res[3]));
    EXPECT_STATUS(bc_undistort_points(&cam, far, res, 3), BC_INVALID_ARGUMENT);
    EXPECT(isnan(res[4]) && isnan(res[5]));
    EXPECT_STATUS(bc_distort_points(&cam, far, res, 3), BC_INVALID_ARGUMENT);

    /* Bad camera in the point functions. */
    bc_camera bad = barrel();
    bad.fy = 0.0;
    EXPECT_STATUS(bc_distort_points(&bad, in, out, 3), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_undistort_points(&bad, in, out, 3), BC_INVALID_ARGUMENT);

    /* f32 twins. */
    float in32[] = {100.0f, 50.0f, 320.0f, 240.0f, 600.0f, 400.0f};
    float mid32[6], out32[6];
    EXPECT_STATUS(bc_distort_points_f32(&cam, in32, mid32, 3), BC_OK);
    EXPECT_STATUS(bc_undistort_points_f32(&cam, mid32, out32, 3), BC_OK);
    for (int i = 0; i < 6; ++i) EXPECT(fabsf(out32[i] - in32[i]) < 2e-3f);
    for (int i = 0; i < 6; ++i) EXPECT(fabs(mid32[i] - mid[i]) < 1e-3);
    EXPECT_STATUS(bc_undistort_points_f32(&cam, mid32, mid32, 3), BC_OK);
    for (int i = 0; i < 6; ++i) EXPECT(mid32[i] == out32[i]);
}

static void domain_and_ranges(void) {
    bc_camera cam = barrel();
    double r_max = 0.0;
    EXPECT_STATUS(bc_fold_radius(&cam, &r_max), BC_OK);
    EXPECT(fabs(r_max - sqrt(1.0 / 1.2)) < 1e-12);
    bc_camera pinhole = {.fx = 500, .fy = 500, .cx = 320, .cy = 240};
    EXPECT_STATUS(bc_fold_radius(&pinhole, &r_max), BC_OK);
    EXPECT(isinf(r_max) && r_max > 0);
    EXPECT_STATUS(bc_fold_radius(&cam, NULL), BC_NULL_POINTER);
    double r_valid = 0.0;
    EXPECT_STATUS(bc_valid_radius(&cam, &r_valid), BC_OK);
    EXPECT(r_valid == sqrt(1.0 / 1.2) || fabs(r_valid - sqrt(1.0 / 1.2)) < 1e-12); /* no tangential terms */
    bc_camera tangential = cam;
    tangential.p1 = 0.002;
    EXPECT_STATUS(bc_valid_radius(&tangential, &r_valid), BC_OK);
    EXPECT(r_valid > 0.0 && r_valid < sqrt(1.0 / 1.2));

    bool valid = false, inside = true;
    EXPECT_STATUS(bc_is_valid_pixel(&cam, 320.0, 240.0, &valid), BC_OK);
    EXPECT(valid);
    EXPECT_STATUS(bc_is_valid_pixel(&cam, 320.0 + 500.0, 240.0, &valid), BC_OK);
    EXPECT(!valid);
    EXPECT_STATUS(bc_image_in_domain(&cam, 640, 480, &inside), BC_OK);
    EXPECT(!inside); /* k1 = -0.4 folds before the corners of a 640x480 image at f = 500 */
    EXPECT_STATUS(bc_image_in_domain(&pinhole, 640, 480, &inside), BC_OK);
    EXPECT(inside);
    EXPECT_STATUS(bc_image_in_domain(&pinhole, 0, 480, &inside), BC_INVALID_ARGUMENT);

    double lo = 7.0, hi = 7.0;
    EXPECT_STATUS(bc_coefficient_interval(&pinhole, 640, 480, BC_K1, 20.0, &lo, &hi), BC_OK);
    EXPECT(lo < 0.0 && hi > 0.0);
    EXPECT_STATUS(bc_coefficient_interval(&pinhole, 640, 480, (bc_coefficient)17, 20.0, &lo, &hi),
                  BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_coefficient_interval(&pinhole, 640, 480, BC_P2, -1.0, &lo, &hi), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_coefficient_interval(&pinhole, 640, 480, BC_P2, NAN, &lo, &hi), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_coefficient_interval(&pinhole, 0, 480, BC_P2, 1.0, &lo, &hi), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_coefficient_interval(&pinhole, 640, 480, BC_P2, 1.0, NULL, &hi), BC_NULL_POINTER);
    EXPECT_STATUS(bc_coefficient_interval(&cam, 640, 480, BC_K2, 1.0, &lo, &hi), BC_INVALID_ARGUMENT);

    bc_camera a = pinhole, b = pinhole;
    EXPECT_STATUS(bc_sample_distortion(&a, 640, 480, 15.0, 99), BC_OK);
    EXPECT_STATUS(bc_sample_distortion(&b, 640, 480, 15.0, 99), BC_OK);
    EXPECT(memcmp(&a, &b, sizeof a) == 0);
    EXPECT(a.fx == pinhole.fx && a.cx == pinhole.cx && a.k1 != 0.0);
    bc_camera c = pinhole;
    EXPECT_STATUS(bc_sample_distortion(&c, 640, 480, 15.0, 100), BC_OK);
    EXPECT(memcmp(&a, &c, sizeof a) != 0);
    bc_camera centre = {.fx = 500, .fy = 500, .cx = 0, .cy = 0};
    EXPECT_STATUS(bc_sample_distortion(&centre, 640, 480, 15.0, 1), BC_INVALID_ARGUMENT);
    EXPECT(centre.k1 == 0.0);
    EXPECT_STATUS(bc_sample_distortion(NULL, 640, 480, 15.0, 1), BC_NULL_POINTER);

    double scale = 0.0;
    EXPECT_STATUS(bc_focal_scale_without_black_pixels(&a, 640, 480, &scale), BC_OK);
    EXPECT(scale > 0.5 && scale < 1.5);
    EXPECT_STATUS(bc_focal_scale_without_black_pixels(&cam, 640, 480, &scale), BC_OUT_OF_DOMAIN);
}

static void maps_and_remap(void) {
    enum { W = 64, H = 48, N = W * H };
    bc_camera cam = {.fx = 60, .fy = 60, .cx = 31.5, .cy = 23.5, .k1 = -0.2, .p1 = 0.001};
    static float mx[N], my[N];
    static int16_t xy[2 * N];
    static uint16_t frac[N];
    EXPECT_STATUS(bc_undistort_map_f32(&cam, NULL, W, H, mx, my, N), BC_OK);
    /* The principal point maps onto itself; the corners sample inwards (barrel). */
    EXPECT(fabsf(mx[23 * W + 31] - 31.0f) < 0.6f && mx[0] > 0.0f && my[0] > 0.0f);
    EXPECT_STATUS(bc_undistort_map_fixed(&cam, NULL, W, H, xy, frac, N), BC_OK);
    for (int i = 0; i < N; i += 97) {
        float u = xy[2 * i] + (frac[i] & 31) / 32.0f, v = xy[2 * i + 1] + (frac[i] >> 5) / 32.0f;
        EXPECT(fabsf(u - mx[i]) <= 1.0f / 64.0f + 1e-4f && fabsf(v - my[i]) <= 1.0f / 64.0f + 1e-4f);
    }
    /* A new camera: only its intrinsics count (NaN coefficients there are ignored). */
    bc_camera wider = {.fx = 40, .fy = 40, .cx = 31.5, .cy = 23.5, .k1 = NAN};
    EXPECT_STATUS(bc_undistort_map_f32(&cam, &wider, W, H, mx, my, N), BC_OK);
    /* Bad calls write nothing. */
    float keep = mx[0];
    EXPECT_STATUS(bc_undistort_map_f32(&cam, NULL, W, H, mx, my, N - 1), BC_BUFFER_TOO_SMALL);
    EXPECT_STATUS(bc_undistort_map_f32(&cam, NULL, 0, H, mx, my, N), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_undistort_map_f32(&cam, NULL, W, H, mx, mx, N), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_undistort_map_f32(&cam, NULL, W, H, NULL, my, N), BC_NULL_POINTER);
    EXPECT_STATUS(bc_undistort_map_f32(NULL, NULL, W, H, mx, my, N), BC_NULL_POINTER);
    bc_camera bad_new = wider;
    bad_new.fx = -1;
    EXPECT_STATUS(bc_undistort_map_f32(&cam, &bad_new, W, H, mx, my, N), BC_INVALID_ARGUMENT);
    EXPECT(mx[0] == keep);
    EXPECT_STATUS(bc_undistort_map_fixed(&cam, NULL, W, H, xy, frac, N - 1), BC_BUFFER_TOO_SMALL);
    EXPECT_STATUS(bc_undistort_map_fixed(&cam, NULL, W, H, xy, NULL, N), BC_NULL_POINTER);

    /* Remap an RGB gradient through the map. */
    static uint8_t src[H][W * 3], dst[H][W * 3 + 5];
    for (int v = 0; v < H; ++v)
        for (int u = 0; u < W * 3; ++u) src[v][u] = (uint8_t)(u + 2 * v);
    EXPECT_STATUS(bc_undistort_map_f32(&cam, NULL, W, H, mx, my, N), BC_OK);
    EXPECT_STATUS(bc_remap_u8(&src[0][0], W, H, W * 3, 3, mx, my, &dst[0][0], W, H, W * 3 + 5), BC_OK);
    int centre = 23 * W + 31;
    int want = (int)(3 * mx[centre] + 2 * my[centre] + 0.5f);
    EXPECT(abs(dst[23][31 * 3] - want) <= 1);
    /* Maps pointing outside give black; NaN too. */
    float out_x[4] = {-50.0f, 1e9f, NAN, 2.0f}, out_y[4] = {0.0f, 0.0f, 0.0f, 1.0f};
    uint8_t small[12];
    EXPECT_STATUS(bc_remap_u8(&src[0][0], W, H, W * 3, 3, out_x, out_y, small, 4, 1, 12), BC_OK);
    EXPECT(small[0] == 0 && small[3] == 0 && small[6] == 0 && small[9] == src[1][6]);
    EXPECT_STATUS(bc_remap_u8(&src[0][0], W, H, W * 3 - 1, 3, mx, my, &dst[0][0], W, H, W * 3 + 5), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_remap_u8(&src[0][0], W, H, W * 3, 2, mx, my, &dst[0][0], W, H, W * 3 + 5), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_remap_u8(&src[0][0], 0, H, W * 3, 3, mx, my, &dst[0][0], W, H, W * 3 + 5), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_remap_u8(&src[0][0], W, H, W * 3, 3, mx, my, (uint8_t *)&src[0][0], W, H, W * 3), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_remap_u8(NULL, W, H, W * 3, 3, mx, my, &dst[0][0], W, H, W * 3 + 5), BC_NULL_POINTER);
    EXPECT_STATUS(bc_remap_u8(&src[0][0], W, H, W * 3, 3, mx, NULL, &dst[0][0], W, H, W * 3 + 5), BC_NULL_POINTER);

    /* On several threads: the same bytes as one thread. */
    static uint8_t banded[H][W * 3 + 5];
    EXPECT_STATUS(bc_remap_u8(&src[0][0], W, H, W * 3, 3, mx, my, &dst[0][0], W, H, W * 3 + 5), BC_OK);
    const uint32_t thread_counts[4] = {0, 2, 3, 64};
    for (int t = 0; t < 4; ++t) {
        memset(banded, 0, sizeof banded);
        EXPECT_STATUS(bc_remap_u8_parallel(&src[0][0], W, H, W * 3, 3, mx, my, &banded[0][0], W, H, W * 3 + 5,
                                           thread_counts[t]),
                      BC_OK);
        for (int v = 0; v < H; ++v) EXPECT(memcmp(banded[v], dst[v], W * 3) == 0);
    }
    EXPECT_STATUS(bc_remap_u8_parallel(&src[0][0], W, H, W * 3, 3, mx, NULL, &banded[0][0], W, H, W * 3 + 5, 2),
                  BC_NULL_POINTER);
}

/* The largest |a - b| over n samples. */
static double max_diff_u8(const uint8_t *a, const uint8_t *b, size_t n) {
    double worst = 0;
    for (size_t i = 0; i < n; ++i) worst = fmax(worst, fabs((double)a[i] - b[i]));
    return worst;
}

static void images_and_rectified_maps(void) {
    enum { W = 64, H = 48, N = W * H, S = W + 7, M = (H - 1) * S + W };
    bc_camera cam = {.fx = 60, .fy = 60, .cx = 31.5, .cy = 23.5, .k1 = -0.2, .p1 = 0.001};
    static float mx[N], my[N], sx[M], sy[M];
    EXPECT_STATUS(bc_undistort_map_f32(&cam, NULL, W, H, mx, my, N), BC_OK);

    /* R NULL or the identity, stride 0: the plain map. A stride: the same rows, gaps kept. */
    const double identity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    static float ix[N], iy[N];
    EXPECT_STATUS(bc_undistort_rectify_map_f32(&cam, identity, NULL, W, H, ix, iy, 0, N), BC_OK);
    EXPECT(memcmp(ix, mx, sizeof mx) == 0 && memcmp(iy, my, sizeof my) == 0);
    for (int i = 0; i < M; ++i) sx[i] = sy[i] = -7.0f;
    EXPECT_STATUS(bc_undistort_rectify_map_f32(&cam, NULL, NULL, W, H, sx, sy, S, M), BC_OK);
    int rows_same = 1, gaps_kept = 1;
    for (int v = 0; v < H; ++v) {
        rows_same &= memcmp(&sx[v * S], &mx[v * W], W * sizeof(float)) == 0;
        rows_same &= memcmp(&sy[v * S], &my[v * W], W * sizeof(float)) == 0;
        for (int u = W; u < S && v + 1 < H; ++u) gaps_kept &= sx[v * S + u] == -7.0f;
    }
    EXPECT(rows_same && gaps_kept);
    EXPECT_STATUS(bc_undistort_rectify_map_f32(&cam, NULL, NULL, W, H, sx, sy, S, M - 1), BC_BUFFER_TOO_SMALL);
    EXPECT_STATUS(bc_undistort_rectify_map_f32(&cam, NULL, NULL, W, H, sx, sy, W - 1, M), BC_INVALID_ARGUMENT);

    /* A half turn about the optical axis, no distortion: (u, v) samples (2cx - u, 2cy - v). */
    bc_camera pinhole = {.fx = 60, .fy = 60, .cx = 31.5, .cy = 23.5};
    const double half_turn[9] = {-1, 0, 0, 0, -1, 0, 0, 0, 1};
    EXPECT_STATUS(bc_undistort_rectify_map_f32(&pinhole, half_turn, NULL, W, H, ix, iy, 0, N), BC_OK);
    double worst = 0;
    for (int v = 0; v < H; ++v)
        for (int u = 0; u < W; ++u)
            worst = fmax(worst, fmax(fabs(ix[v * W + u] - (63.0 - u)), fabs(iy[v * W + u] - (47.0 - v))));
    EXPECT(worst < 1e-4);
    const double singular[9] = {0};
    const double not_finite[9] = {1, 0, 0, 0, NAN, 0, 0, 0, 1};
    EXPECT_STATUS(bc_undistort_rectify_map_f32(&cam, singular, NULL, W, H, ix, iy, 0, N), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_undistort_rectify_map_f32(&cam, not_finite, NULL, W, H, ix, iy, 0, N), BC_INVALID_ARGUMENT);

    /* Fixed-point maps with a stride: each entry within 1/64 px of the float map. */
    static int16_t xy[2 * M];
    static uint16_t frac[M];
    EXPECT_STATUS(bc_undistort_rectify_map_fixed(&cam, NULL, NULL, W, H, xy, frac, S, M), BC_OK);
    int fixed_close = 1;
    for (int v = 0; v < H; ++v)
        for (int u = 0; u < W; ++u) {
            int i = v * S + u;
            float fu = xy[2 * i] + (frac[i] & 31) / 32.0f, fv = xy[2 * i + 1] + (frac[i] >> 5) / 32.0f;
            fixed_close &= fabsf(fu - mx[v * W + u]) <= 1.0f / 64 + 1e-4f && fabsf(fv - my[v * W + u]) <= 1.0f / 64 + 1e-4f;
        }
    EXPECT(fixed_close);

    /* The distort map inverts the model: distorting where it samples gives the pixel back. */
    static float dx[N], dy[N];
    size_t unmapped = 99;
    EXPECT_STATUS(bc_distort_map_f32(&cam, NULL, NULL, W, H, dx, dy, 0, N, &unmapped), BC_OK);
    EXPECT(unmapped == 0);
    double round_trip = 0;
    for (int i = 0; i < N; i += 7) {
        double ideal[2] = {dx[i], dy[i]}, back[2];
        EXPECT_STATUS(bc_distort_points(&cam, ideal, back, 1), BC_OK);
        round_trip = fmax(round_trip, fmax(fabs(back[0] - i % W), fabs(back[1] - i / W)));
    }
    EXPECT(round_trip < 1e-3);
    bc_camera folding = cam;
    folding.k1 = -2.0;
    EXPECT_STATUS(bc_distort_map_f32(&folding, NULL, NULL, W, H, dx, dy, 0, N, &unmapped), BC_OK);
    EXPECT(unmapped > 0 && isnan(dx[0]));

    /* bc_remap on 8-bit RGB: bc_remap_u8's bytes, on any thread count. */
    static uint8_t src8[H][W * 3], want8[H][W * 3], got8[H][W * 3];
    for (int v = 0; v < H; ++v)
        for (int u = 0; u < W * 3; ++u) src8[v][u] = (uint8_t)((u * 7 + v * 13) ^ (u / 5));
    EXPECT_STATUS(bc_remap_u8(&src8[0][0], W, H, W * 3, 3, mx, my, &want8[0][0], W, H, W * 3), BC_OK);
    bc_image s8 = {.data = src8, .width = W, .height = H, .stride = W * 3, .channels = 3, .pixel_type = BC_PIXEL_U8};
    bc_image d8 = s8;
    d8.data = got8;
    const uint32_t thread_counts[3] = {1, 0, 3};
    for (int t = 0; t < 3; ++t) {
        bc_remap_options opts;
        EXPECT_STATUS(bc_remap_options_default(&opts), BC_OK);
        opts.threads = thread_counts[t];
        memset(got8, 0, sizeof got8);
        EXPECT_STATUS(bc_remap(&s8, mx, my, 0, &d8, &opts), BC_OK);
        EXPECT(memcmp(got8, want8, sizeof got8) == 0);
    }
    memset(got8, 0, sizeof got8);
    EXPECT_STATUS(bc_remap(&s8, sx, sy, S, &d8, NULL), BC_OK);
    EXPECT(memcmp(got8, want8, sizeof got8) == 0);

    /* Fixed maps: the bytes of the float map holding the positions they encode. */
    static float fx_[M], fy_[M];
    for (int i = 0; i < M; ++i) {
        fx_[i] = xy[2 * i] + (frac[i] & 31) / 32.0f;
        fy_[i] = xy[2 * i + 1] + (frac[i] >> 5) / 32.0f;
    }
    static uint8_t from_float[H][W * 3];
    EXPECT_STATUS(bc_remap(&s8, fx_, fy_, S, &(bc_image){.data = from_float, .width = W, .height = H,
                                                         .stride = W * 3, .channels = 3, .pixel_type = BC_PIXEL_U8},
                           NULL),
                  BC_OK);
    EXPECT_STATUS(bc_remap_fixed(&s8, xy, frac, S, &d8, NULL), BC_OK);
    EXPECT(memcmp(got8, from_float, sizeof got8) == 0);

    /* A float mesh with a vertex at every pixel (evaluated in f64, the map in f32) is within a
       level of the dense map's bytes; a coarse TI LDC mesh decodes and remaps (its accuracy
       is tested in Rust; on this sharp texture 1/8 px moves a sample by up to 40 levels). */
    size_t elements = 0;
    EXPECT_STATUS(bc_mesh_size(W, H, 0, BC_MESH_F32, &elements, NULL, NULL), BC_OK);
    float *fine = malloc(elements * sizeof *fine);
    EXPECT_STATUS(bc_mesh_build(&cam, NULL, W, H, 0, BC_MESH_F32, fine, elements, NULL), BC_OK);
    EXPECT_STATUS(bc_remap_mesh(&s8, fine, elements, BC_MESH_F32, 0, &d8, NULL), BC_OK);
    EXPECT(max_diff_u8(&got8[0][0], &want8[0][0], sizeof got8) <= 1);
    EXPECT_STATUS(bc_remap_mesh(&s8, fine, elements - 1, BC_MESH_F32, 0, &d8, NULL), BC_BUFFER_TOO_SMALL);
    EXPECT_STATUS(bc_remap_mesh(&s8, fine, elements, BC_MESH_F32, 11, &d8, NULL), BC_INVALID_ARGUMENT);
    free(fine);
    EXPECT_STATUS(bc_mesh_size(W, H, 3, BC_MESH_TI_LDC, &elements, NULL, NULL), BC_OK);
    int16_t *ldc = malloc(elements * sizeof *ldc);
    EXPECT_STATUS(bc_mesh_build(&cam, NULL, W, H, 3, BC_MESH_TI_LDC, ldc, elements, NULL), BC_OK);
    EXPECT_STATUS(bc_remap_mesh(&s8, ldc, elements, BC_MESH_TI_LDC, 3, &d8, NULL), BC_OK);
    EXPECT(max_diff_u8(&got8[0][0], &want8[0][0], sizeof got8) <= 40);
    EXPECT_STATUS(bc_remap_mesh(&s8, ldc, elements, 9, 3, &d8, NULL), BC_INVALID_ARGUMENT);
    free(ldc);

    /* 16-bit and float images: a linear ramp interpolates to itself inside the image. */
    static uint16_t src16[H][W], got16[H][W];
    static float srcf[H][W], gotf[H][W];
    for (int v = 0; v < H; ++v)
        for (int u = 0; u < W; ++u) {
            src16[v][u] = (uint16_t)(600 * u + 300 * v);
            srcf[v][u] = 0.25f * u - 1.5f * v;
        }
    bc_image s16 = {.data = src16, .width = W, .height = H, .stride = sizeof src16[0], .channels = 1,
                    .pixel_type = BC_PIXEL_U16};
    bc_image d16 = s16;
    d16.data = got16;
    bc_image sf = {.data = srcf, .width = W, .height = H, .stride = sizeof srcf[0], .channels = 1,
                   .pixel_type = BC_PIXEL_F32};
    bc_image df = sf;
    df.data = gotf;
    EXPECT_STATUS(bc_remap(&s16, mx, my, 0, &d16, NULL), BC_OK);
    EXPECT_STATUS(bc_remap(&sf, mx, my, 0, &df, NULL), BC_OK);
    double err16 = 0, errf = 0;
    for (int i = 0; i < N; ++i) {
        if (mx[i] < 0 || my[i] < 0 || mx[i] > W - 1 || my[i] > H - 1) continue;
        err16 = fmax(err16, fabs(got16[i / W][i % W] - (600.0 * mx[i] + 300.0 * my[i])));
        errf = fmax(errf, fabs(gotf[i / W][i % W] - (0.25 * mx[i] - 1.5 * my[i])));
    }
    EXPECT(err16 <= 1.0 && errf < 1e-4);

    /* Borders and nearest: outside samples take the border value (saturated to the type) or
       the nearest edge pixel; nearest sampling takes the closest pixel. */
    float px[3] = {-50.0f, 2.4f, 1e9f}, py[3] = {0.0f, 1.6f, 5.0f};
    uint8_t three[9];
    bc_image d3 = {.data = three, .width = 3, .height = 1, .stride = 9, .channels = 3, .pixel_type = BC_PIXEL_U8};
    bc_remap_options opts;
    bc_remap_options_default(&opts);
    opts.border_value = 300;
    EXPECT_STATUS(bc_remap(&s8, px, py, 0, &d3, &opts), BC_OK);
    EXPECT(three[0] == 255 && three[8] == 255);
    opts.border = BC_BORDER_REPLICATE;
    opts.interpolation = BC_INTER_NEAREST;
    EXPECT_STATUS(bc_remap(&s8, px, py, 0, &d3, &opts), BC_OK);
    EXPECT(three[0] == src8[0][0] && three[3] == src8[2][2 * 3] && three[6] == src8[5][(W - 1) * 3]);

    /* Bad views and options: an error, nothing written. */
    memset(got8, 0, sizeof got8);
    bc_image bad = s8;
    bad.pixel_type = 7;
    EXPECT_STATUS(bc_remap(&bad, mx, my, 0, &d8, NULL), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_remap(&s16, mx, my, 0, &d8, NULL), BC_INVALID_ARGUMENT);
    bad = sf;
    bad.stride = sizeof srcf[0] + 2;
    EXPECT_STATUS(bc_remap(&bad, mx, my, 0, &df, NULL), BC_INVALID_ARGUMENT);
    bad = sf;
    bad.data = (uint8_t *)srcf + 1;
    EXPECT_STATUS(bc_remap(&bad, mx, my, 0, &df, NULL), BC_INVALID_ARGUMENT);
    bad = s8;
    bad.channels = 2;
    EXPECT_STATUS(bc_remap(&bad, mx, my, 0, &d8, NULL), BC_INVALID_ARGUMENT);
    bad = s8;
    bad.data = NULL;
    EXPECT_STATUS(bc_remap(&bad, mx, my, 0, &d8, NULL), BC_NULL_POINTER);
    EXPECT_STATUS(bc_remap(&s8, mx, my, 0, NULL, NULL), BC_NULL_POINTER);
    EXPECT_STATUS(bc_remap(&s8, NULL, my, 0, &d8, NULL), BC_NULL_POINTER);
    EXPECT_STATUS(bc_remap(&s8, mx, my, W - 1, &d8, NULL), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_remap(&s8, mx, my, 0, &s8, NULL), BC_INVALID_ARGUMENT);
    bc_image over_map = d8;
    over_map.data = mx;
    EXPECT_STATUS(bc_remap(&s8, mx, my, 0, &over_map, NULL), BC_INVALID_ARGUMENT);
    bc_remap_options_default(&opts);
    opts.interpolation = 5;
    EXPECT_STATUS(bc_remap(&s8, mx, my, 0, &d8, &opts), BC_INVALID_ARGUMENT);
    bc_remap_options_default(&opts);
    opts.border = 9;
    EXPECT_STATUS(bc_remap(&s8, mx, my, 0, &d8, &opts), BC_INVALID_ARGUMENT);
    bc_remap_options_default(&opts);
    opts.border_value = NAN;
    EXPECT_STATUS(bc_remap(&s8, mx, my, 0, &d8, &opts), BC_INVALID_ARGUMENT);
    EXPECT(strstr(bc_last_error_message(), "border_value") != NULL);
    EXPECT(strchr(bc_last_error_message(), '`') == NULL);
    uint8_t zero[sizeof got8] = {0};
    EXPECT(memcmp(got8, zero, sizeof got8) == 0);
}

static void meshes_and_new_camera(void) {
    bc_camera cam = {.fx = 500, .fy = 500, .cx = 319.5, .cy = 239.5, .k1 = -0.25, .k2 = 0.06, .p1 = 0.0005};
    size_t elements = 0;
    uint32_t cols = 0, rows = 0;
    EXPECT_STATUS(bc_mesh_size(1920, 1080, 3, BC_MESH_TI_LDC, &elements, &cols, &rows), BC_OK);
    EXPECT(cols == 241 && rows == 136 && elements == 488u * 136u);
    EXPECT_STATUS(bc_mesh_size(1920, 1080, 4, BC_MESH_DW100, &elements, NULL, NULL), BC_OK);
    EXPECT(elements == 121u * 69u);
    EXPECT_STATUS(bc_mesh_size(1920, 1080, 3, BC_MESH_DW100, &elements, NULL, NULL), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_mesh_size(1920, 1080, 11, BC_MESH_F32, &elements, NULL, NULL), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_mesh_size(1920, 1080, 3, (bc_mesh_format)9, &elements, NULL, NULL), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_mesh_size(0, 1080, 3, BC_MESH_F32, &elements, NULL, NULL), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_mesh_size(1920, 1080, 3, BC_MESH_F32, NULL, NULL, NULL), BC_NULL_POINTER);

    static int16_t ti[8 * 21 * 61];
    double err_ti = -1.0, err_f32 = -1.0, err_dw = -1.0;
    EXPECT_STATUS(bc_mesh_size(640, 480, 3, BC_MESH_TI_LDC, &elements, &cols, &rows), BC_OK);
    EXPECT(elements <= sizeof ti / sizeof ti[0]);
    EXPECT_STATUS(bc_mesh_build(&cam, NULL, 640, 480, 3, BC_MESH_TI_LDC, ti, elements, &err_ti), BC_OK);
    EXPECT(err_ti > 0.0 && err_ti < 0.2);
    /* Vertex (0, 0) of output pixel (0, 0): its offset is where (0, 0) samples, in 1/8 px. */
    float mx[1], my[1];
    bc_camera one = cam;
    EXPECT_STATUS(bc_undistort_map_f32(&one, NULL, 1, 1, mx, my, 1), BC_OK);
    EXPECT(abs(ti[0] - (int)lrintf(mx[0] * 8.0f)) <= 1 && abs(ti[1] - (int)lrintf(my[0] * 8.0f)) <= 1);
    EXPECT_STATUS(bc_mesh_build(&cam, NULL, 640, 480, 3, BC_MESH_TI_LDC, ti, elements - 1, NULL), BC_BUFFER_TOO_SMALL);
    static float f32mesh[2 * 81 * 61];
    EXPECT_STATUS(bc_mesh_size(640, 480, 3, BC_MESH_F32, &elements, NULL, NULL), BC_OK);
    EXPECT_STATUS(bc_mesh_build(&cam, NULL, 640, 480, 3, BC_MESH_F32, f32mesh, elements, &err_f32), BC_OK);
    EXPECT(err_f32 < err_ti);
    static uint32_t dw[41 * 31];
    EXPECT_STATUS(bc_mesh_size(640, 480, 4, BC_MESH_DW100, &elements, NULL, NULL), BC_OK);
    EXPECT(elements == 41u * 31u);
    EXPECT_STATUS(bc_mesh_build(&cam, NULL, 640, 480, 4, BC_MESH_DW100, dw, elements, &err_dw), BC_OK);
    EXPECT(err_dw > 0.0 && err_dw < 0.5 && (dw[0] & 0xFFFF) == (uint32_t)lrintf(mx[0] * 16.0f));
    EXPECT_STATUS(bc_mesh_build(&cam, NULL, 640, 480, 4, BC_MESH_DW100, (char *)dw + 2, 10, NULL), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_mesh_build(&cam, NULL, 640, 480, 4, BC_MESH_DW100, NULL, elements, NULL), BC_NULL_POINTER);

    bc_camera new_cam = {0};
    bc_roi roi = {0};
    EXPECT_STATUS(bc_optimal_new_camera(&cam, 640, 480, 0.0, 640, 480, &new_cam, &roi), BC_OK);
    EXPECT(new_cam.fx > 300 && new_cam.fx < 500 && new_cam.k1 == 0.0 && roi.width > 600 && roi.height > 440);
    bc_camera wide = {0};
    EXPECT_STATUS(bc_optimal_new_camera(&cam, 640, 480, 1.0, 640, 480, &wide, NULL), BC_OK);
    EXPECT(wide.fx < new_cam.fx);
    EXPECT_STATUS(bc_optimal_new_camera(&cam, 640, 480, 2.0, 640, 480, &wide, NULL), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_optimal_new_camera(&cam, 640, 480, 0.0, 640, 480, NULL, NULL), BC_NULL_POINTER);
}

/* Bars drawn straight in a 320x240 gray image (horizontal in the top half, vertical in the
 * bottom half): the lines of a camera without distortion. */
static uint8_t bars[240 * 320];
static void draw_bars(void) {
    for (int y = 0; y < 240; ++y)
        for (int x = 0; x < 320; ++x) {
            int v = y < 120 ? y : x;
            bars[y * 320 + x] = (v % 40 >= 17 && v % 40 < 23) ? 190 : 60;
        }
}

static void refinement(void) {
    draw_bars();
    bc_refine_options options;
    EXPECT_STATUS(bc_refine_options_default(NULL), BC_NULL_POINTER);
    EXPECT_STATUS(bc_refine_options_default(&options), BC_OK);
    EXPECT(options.edge_sigma > 0 && options.min_lines >= 1 && options.max_iterations >= 1);
    /* A first estimate with barrel distortion the straight bars do not have. */
    bc_camera first = {0}, out = {0}, untouched = {0};
    EXPECT_STATUS(bc_camera_from_hfov(70.0, 320, 240, 159.5, 119.5, &first), BC_OK);
    first.k1 = -0.1;
    bc_refine_report report;
    EXPECT_STATUS(bc_refine_u8(&first, bars, 320, 240, 320, 1, &options, &out, &report), BC_OK);
    EXPECT(report.outcome == BC_REFINE_APPLIED);
    EXPECT(report.lines >= 4 && report.points > 0 && report.curves >= report.lines / 2);
    EXPECT(report.rms_after_px < report.rms_before_px);
    EXPECT(report.confidence > 0.0 && report.confidence <= 1.0);
    EXPECT(report.first_estimate.k1 == first.k1);
    EXPECT(fabs(out.k1) < 0.07 && out.fx == first.fx);
    /* NULL options mean the defaults; the report may be NULL. */
    bc_camera again = {0};
    EXPECT_STATUS(bc_refine_u8(&first, bars, 320, 240, 320, 1, NULL, &again, NULL), BC_OK);
    EXPECT(again.k1 == out.k1 && again.cx == out.cx);
    /* A flat image has no lines: the first estimate stands. */
    static uint8_t flat[240 * 320];
    memset(flat, 128, sizeof flat);
    EXPECT_STATUS(bc_refine_u8(&first, flat, 320, 240, 320, 1, NULL, &out, &report), BC_OK);
    EXPECT(report.outcome == BC_REFINE_TOO_FEW_LINES && out.k1 == first.k1 && out.cx == first.cx);
    /* Bad input. */
    EXPECT_STATUS(bc_refine_u8(NULL, bars, 320, 240, 320, 1, NULL, &out, NULL), BC_NULL_POINTER);
    EXPECT_STATUS(bc_refine_u8(&first, NULL, 320, 240, 320, 1, NULL, &out, NULL), BC_NULL_POINTER);
    EXPECT_STATUS(bc_refine_u8(&first, bars, 320, 240, 320, 1, NULL, NULL, NULL), BC_NULL_POINTER);
    EXPECT_STATUS(bc_refine_u8(&first, bars, 320, 240, 100, 1, NULL, &untouched, NULL), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_refine_u8(&first, bars, 0, 240, 320, 1, NULL, &untouched, NULL), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_refine_u8(&first, bars, 320, 240, 320, 2, NULL, &untouched, NULL), BC_INVALID_ARGUMENT);
    bc_refine_options bad = options;
    bad.edge_sigma = NAN;
    EXPECT_STATUS(bc_refine_u8(&first, bars, 320, 240, 320, 1, &bad, &untouched, NULL), BC_INVALID_ARGUMENT);
    bad = options;
    bad.min_lines = 0;
    EXPECT_STATUS(bc_refine_u8(&first, bars, 320, 240, 320, 1, &bad, &untouched, NULL), BC_INVALID_ARGUMENT);
    bc_camera folding = first;
    folding.k1 = -3.0;
    EXPECT_STATUS(bc_refine_u8(&folding, bars, 320, 240, 320, 1, NULL, &untouched, NULL), BC_INVALID_ARGUMENT);
    EXPECT(untouched.fx == 0.0);
}

#if defined(BC_FEATURE_ONNX)
/* The estimator, on the tiny test model named by BC_TINY_MODEL (the Rust test sets it). */
static void estimator(void) {
    const char *tiny = getenv("BC_TINY_MODEL");
    if (!tiny) return;
    bc_estimator *est = NULL;
    EXPECT_STATUS(bc_estimator_new(tiny, NULL), BC_NULL_POINTER);
    EXPECT_STATUS(bc_estimator_new("/nonexistent/model.onnx", &est), BC_INVALID_ARGUMENT);
    EXPECT(est == NULL);
    EXPECT_STATUS(bc_estimator_new(tiny, &est), BC_OK);
    EXPECT(est != NULL);
    static uint8_t pixels[48 * 64 * 3];
    for (size_t i = 0; i < sizeof pixels; ++i) pixels[i] = (uint8_t)(i * 31 % 251);
    bc_camera cam = {0}, untouched = {0};
    EXPECT_STATUS(bc_estimator_estimate_u8(est, pixels, 64, 48, 64 * 3, 3, &cam), BC_OK);
    EXPECT(cam.fx > 0 && cam.fx == cam.fy && cam.cx > 0 && cam.cx < 64 && cam.cy > 0 && cam.cy < 48);
    EXPECT_STATUS(bc_estimator_estimate_u8(NULL, pixels, 64, 48, 64 * 3, 3, &cam), BC_NULL_POINTER);
    EXPECT_STATUS(bc_estimator_estimate_u8(est, NULL, 64, 48, 64 * 3, 3, &cam), BC_NULL_POINTER);
    EXPECT_STATUS(bc_estimator_estimate_u8(est, pixels, 64, 48, 64 * 3, 3, NULL), BC_NULL_POINTER);
    EXPECT_STATUS(bc_estimator_estimate_u8(est, pixels, 64, 48, 64 * 3, 2, &untouched), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_estimator_estimate_u8(est, pixels, 64, 48, 10, 3, &untouched), BC_INVALID_ARGUMENT);
    EXPECT_STATUS(bc_estimator_estimate_u8(est, pixels, 0, 48, 64 * 3, 3, &untouched), BC_INVALID_ARGUMENT);
    EXPECT(untouched.fx == 0.0);
    /* The refined variant: its report carries the network's own camera. */
    bc_camera refined = {0};
    bc_refine_report report;
    EXPECT_STATUS(bc_estimator_estimate_refined_u8(est, pixels, 64, 48, 64 * 3, 3, NULL, &refined, &report), BC_OK);
    EXPECT(report.first_estimate.fx == cam.fx && report.first_estimate.k1 == cam.k1);
    EXPECT(refined.fx == cam.fx);
    if (report.outcome != BC_REFINE_APPLIED) EXPECT(refined.k1 == cam.k1 && refined.cx == cam.cx);
    EXPECT_STATUS(bc_estimator_estimate_refined_u8(est, pixels, 64, 48, 64 * 3, 3, NULL, &refined, NULL), BC_OK);
    EXPECT_STATUS(bc_estimator_estimate_refined_u8(NULL, pixels, 64, 48, 64 * 3, 3, NULL, &refined, NULL), BC_NULL_POINTER);
    EXPECT_STATUS(bc_estimator_estimate_refined_u8(est, pixels, 64, 48, 64 * 3, 3, NULL, NULL, NULL), BC_NULL_POINTER);
    bc_refine_options bad;
    bc_refine_options_default(&bad);
    bad.prior_sigma = -1.0;
    EXPECT_STATUS(bc_estimator_estimate_refined_u8(est, pixels, 64, 48, 64 * 3, 3, &bad, &untouched, NULL), BC_INVALID_ARGUMENT);
    EXPECT(untouched.fx == 0.0);
    /* The tiny model has no uncertainty output: NaN, the model does not say. */
    double sigma[8] = {0};
    EXPECT(bc_estimator_has_uncertainty(est) == 0 && bc_estimator_has_uncertainty(NULL) == 0);
    bc_camera same = {0};
    EXPECT_STATUS(bc_estimator_estimate_sigma_u8(est, pixels, 64, 48, 64 * 3, 3, &same, sigma), BC_OK);
    EXPECT(same.fx == cam.fx && same.k1 == cam.k1);
    for (int i = 0; i < 8; ++i) EXPECT(isnan(sigma[i]));
    EXPECT_STATUS(bc_estimator_estimate_sigma_u8(est, pixels, 64, 48, 64 * 3, 3, &same, NULL), BC_OK);
    EXPECT_STATUS(bc_estimator_estimate_sigma_u8(est, pixels, 64, 48, 64 * 3, 3, NULL, sigma), BC_NULL_POINTER);
    /* No lens head: no expected error. */
    double expected = 0.0;
    EXPECT(bc_estimator_has_lens_head(est) == 0 && bc_estimator_has_lens_head(NULL) == 0);
    EXPECT_STATUS(bc_estimator_estimate_error_u8(est, pixels, 64, 48, 64 * 3, 3, &same, &expected), BC_OK);
    EXPECT(same.fx == cam.fx && same.k1 == cam.k1 && isnan(expected));
    EXPECT_STATUS(bc_estimator_estimate_error_u8(est, pixels, 64, 48, 64 * 3, 3, &same, NULL), BC_OK);
    EXPECT_STATUS(bc_estimator_estimate_error_u8(NULL, pixels, 64, 48, 64 * 3, 3, &same, &expected), BC_NULL_POINTER);
    EXPECT_STATUS(bc_estimator_estimate_error_u8(est, pixels, 64, 48, 64 * 3, 3, NULL, &expected), BC_NULL_POINTER);
    bc_estimator_free(est);
    /* The built-in model has one: a positive, finite expected error. */
    EXPECT_STATUS(bc_estimator_new(NULL, &est), BC_OK);
    EXPECT(bc_estimator_has_lens_head(est) == 1);
    EXPECT_STATUS(bc_estimator_estimate_error_u8(est, pixels, 64, 48, 64 * 3, 3, &same, &expected), BC_OK);
    EXPECT(expected > 0.0 && isfinite(expected));
    bc_estimator_free(est);
    /* One that has: positive, finite standard deviations. */
    const char *with_sigma = getenv("BC_SIGMA_MODEL");
    if (with_sigma) {
        EXPECT_STATUS(bc_estimator_new(with_sigma, &est), BC_OK);
        EXPECT(bc_estimator_has_uncertainty(est) == 1);
        EXPECT_STATUS(bc_estimator_estimate_sigma_u8(est, pixels, 64, 48, 64 * 3, 3, &same, sigma), BC_OK);
        for (int i = 0; i < 8; ++i) EXPECT(sigma[i] > 0.0 && isfinite(sigma[i]));
        bc_estimator_free(est);
    }
    bc_estimator_free(NULL);
}
#endif

int main(void) {
    camera_construction();
    refinement();
#if defined(BC_FEATURE_ONNX)
    estimator();
#endif
    maps_and_remap();
    images_and_rectified_maps();
    meshes_and_new_camera();
    points();
    domain_and_ranges();
    printf("%d passed, %d failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
