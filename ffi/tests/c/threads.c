/*
 * The header's thread-safety statement, tested: THREADS threads run the same calls at once
 * (points, maps, remap, meshes, the optimal camera, refinement and, with the estimator, one
 * estimator shared by all) and each must get what one thread got alone; each thread's last
 * error stays its own while the others fail with theirs. Run by ffi/tests/c_programs.rs.
 * Prints "N passed, M failed" and exits non-zero on any failure.
 */
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "brown_conrady.h"

enum { THREADS = 8, ROUNDS = 4, W = 96, H = 64, N = W * H, POINTS = 500 };

/* What one thread computes; the reference is the same struct filled before the threads. */
typedef struct {
    double undistorted[2 * POINTS];
    float map_x[N], map_y[N];
    uint8_t remapped[N * 3];
    int16_t mesh[4096];
    bc_camera optimal, refined;
#if defined(BC_FEATURE_ONNX)
    bc_camera estimated;
#endif
} results;

static const bc_camera camera = {.fx = 90, .fy = 91, .cx = 47.5, .cy = 31.2, .k1 = -0.25, .k2 = 0.05, .p1 = 0.0008};
static double distorted[2 * POINTS];
static uint8_t photo[N * 3];
static results reference;
static pthread_barrier_t all_failed;
#if defined(BC_FEATURE_ONNX)
static bc_estimator *shared_estimator;
#endif

/* Runs every call once into *r; returns the number of calls that did not return BC_OK. */
static int compute(results *r) {
    int bad = 0;
    size_t mesh_len = 0;
    bad += bc_undistort_points(&camera, distorted, r->undistorted, POINTS) != BC_OK;
    bad += bc_undistort_map_f32(&camera, NULL, W, H, r->map_x, r->map_y, N) != BC_OK;
    bad += bc_remap_u8(photo, W, H, W * 3, 3, r->map_x, r->map_y, r->remapped, W, H, W * 3) != BC_OK;
    bad += bc_mesh_size(W, H, 3, BC_MESH_TI_LDC, &mesh_len, NULL, NULL) != BC_OK;
    bad += mesh_len > sizeof r->mesh / sizeof r->mesh[0];
    bad += bc_mesh_build(&camera, NULL, W, H, 3, BC_MESH_TI_LDC, r->mesh, mesh_len, NULL) != BC_OK;
    bad += bc_optimal_new_camera(&camera, W, H, 0.0, W, H, &r->optimal, NULL) != BC_OK;
    bad += bc_refine_u8(&camera, photo, W, H, W * 3, 3, NULL, &r->refined, NULL) != BC_OK;
#if defined(BC_FEATURE_ONNX)
    if (shared_estimator)
        bad += bc_estimator_estimate_u8(shared_estimator, photo, W, H, W * 3, 3, &r->estimated) != BC_OK;
#endif
    return bad;
}

/* Which camera field each thread spoils, so that its error message names it. */
static const char *const fields[THREADS] = {"fx", "fy", "cx", "cy", "k1", "k2", "k3", "p1"};

typedef struct {
    int index;
    int failures; /* calls that failed, results that differ, messages that were not its own */
    results r;
} worker;

static void *work(void *arg) {
    worker *w = arg;
    for (int round = 0; round < ROUNDS; ++round) {
        w->failures += compute(&w->r);
        w->failures += memcmp(&w->r, &reference, sizeof reference) != 0;
    }
    bc_camera spoilt = camera;
    double *field[THREADS] = {&spoilt.fx, &spoilt.fy, &spoilt.cx, &spoilt.cy,
                              &spoilt.k1, &spoilt.k2, &spoilt.k3, &spoilt.p1};
    *field[w->index] = NAN;
    w->failures += bc_camera_validate(&spoilt) != BC_INVALID_ARGUMENT;
    pthread_barrier_wait(&all_failed); /* every thread has now failed with its own field */
    w->failures += strstr(bc_last_error_message(), fields[w->index]) == NULL;
    for (int other = 0; other < THREADS; ++other) {
        char quoted[8];
        snprintf(quoted, sizeof quoted, " %s:", fields[other]);
        if (other != w->index) w->failures += strstr(bc_last_error_message(), quoted) != NULL;
    }
    return NULL;
}

int main(void) {
    for (int i = 0; i < POINTS; ++i) {
        distorted[2 * i] = (i * 37) % W;
        distorted[2 * i + 1] = (i * 11) % H;
    }
    /* A frame of straight bars, so that the refinement has lines to use. */
    for (int v = 0; v < H; ++v)
        for (int u = 0; u < W; ++u)
            for (int c = 0; c < 3; ++c) photo[(v * W + u) * 3 + c] = ((u / 12 + v / 12) % 2) ? 220 : 30;
#if defined(BC_FEATURE_ONNX)
    const char *tiny = getenv("BC_TINY_MODEL");
    if (tiny && bc_estimator_new(tiny, &shared_estimator) != BC_OK) {
        fprintf(stderr, "cannot load %s: %s\n", tiny, bc_last_error_message());
        return 1;
    }
#endif
    int passed = 0, failed = 0;
    if (compute(&reference) != 0) {
        fprintf(stderr, "a call failed on one thread: %s\n", bc_last_error_message());
        return 1;
    }
    pthread_barrier_init(&all_failed, NULL, THREADS);
    static worker workers[THREADS];
    pthread_t threads[THREADS];
    for (int t = 0; t < THREADS; ++t) {
        workers[t].index = t;
        if (pthread_create(&threads[t], NULL, work, &workers[t]) != 0) {
            fprintf(stderr, "pthread_create failed\n");
            return 1;
        }
    }
    for (int t = 0; t < THREADS; ++t) {
        pthread_join(threads[t], NULL);
        if (workers[t].failures == 0) {
            ++passed;
        } else {
            ++failed;
            fprintf(stderr, "thread %d: %d failures\n", t, workers[t].failures);
        }
    }
    pthread_barrier_destroy(&all_failed);
#if defined(BC_FEATURE_ONNX)
    bc_estimator_free(shared_estimator);
#endif
    printf("%d passed, %d failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
