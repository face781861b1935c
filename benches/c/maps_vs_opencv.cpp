// The C ABI's maps and remap beside OpenCV's C++ calls on the same machine in the same run
// (issue 18's "maps through the C ABI" and remap figures): 1920x1080, the benchmark camera
// of benches/points.rs (90 degree H-FOV, the strong lens), one thread for both. Each pair
// runs alternately, ours then OpenCV's, 25 times, so that both see the same drift of a shared
// machine; prints the best run of each, in ms, and the ratio (ours / OpenCV's time: below 1
// is faster). The remaps of gray, RGB and RGBA frames also give the ratio to OpenCV's
// fastest remap of the same frame (float or fixed maps), the figure issue 18 sets at 0.5,
// and a memory bound measured in the same run: the time to copy the frame (read the source,
// write the destination) plus the time to read the map, each best of 25, which no remap
// through that map can beat on one core.
//
//   bash benches/c/run.sh        (builds the library, this program, and runs it)
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "brown_conrady.h"

template <typename F> static double ms(F&& f) {
    auto t0 = std::chrono::steady_clock::now();
    f();
    auto t1 = std::chrono::steady_clock::now();
    return std::chrono::duration<double, std::milli>(t1 - t0).count();
}

struct pair_ms {
    double ours, theirs;
};

// The best of `repeats` alternate runs of `ours` and `theirs`.
template <typename F, typename G> static pair_ms best_pair(F&& ours, G&& theirs, int repeats = 25) {
    pair_ms best = {1e30, 1e30};
    for (int i = 0; i < repeats; ++i) {
        best.ours = std::fmin(best.ours, ms(ours));
        best.theirs = std::fmin(best.theirs, ms(theirs));
    }
    return best;
}

// Reads every 64-bit word of `bytes` bytes at `data` (a multiple of 8) and returns their sum,
// so that the reads are not optimized away.
static uint64_t read_all(const void* data, size_t bytes) {
    const uint64_t* words = static_cast<const uint64_t*>(data);
    uint64_t sum = 0;
    for (size_t i = 0; i < bytes / 8; ++i) sum += words[i];
    return sum;
}

// The best of 25 runs of `f`.
template <typename F> static double best_of(F&& f) {
    double best = 1e30;
    for (int i = 0; i < 25; ++i) best = std::fmin(best, ms(f));
    return best;
}

int main() {
    cv::setNumThreads(1);
    const int W = 1920, H = 1080;
    const double f = (W / 2.0) / std::tan(M_PI / 4.0), cx = 959.5, cy = 539.5;
    const double K[9] = {f, 0, cx, 0, f, cy, 0, 0, 1};
    const double D[5] = {-0.28, 0.09, 0.0007, -0.0004, -0.012};  // OpenCV's order
    bc_camera cam;
    if (bc_camera_from_opencv(K, D, 5, &cam) != BC_OK) {
        std::fprintf(stderr, "%s\n", bc_last_error_message());
        return 1;
    }
    const cv::Mat k(3, 3, CV_64F, const_cast<double*>(K)), d(1, 5, CV_64F, const_cast<double*>(D));
    const size_t n = size_t(W) * H;
    std::vector<float> mx(n), my(n);
    std::vector<int16_t> xy(2 * n);
    std::vector<uint16_t> frac(n);
    cv::Mat cv_x, cv_y, cv_xy, cv_frac;
    cv::initUndistortRectifyMap(k, d, cv::Mat(), k, cv::Size(W, H), CV_32FC1, cv_x, cv_y);
    cv::initUndistortRectifyMap(k, d, cv::Mat(), k, cv::Size(W, H), CV_16SC2, cv_xy, cv_frac);
    std::printf("1920x1080, one thread, best of 25 alternate runs; OpenCV %s (C++)\n", CV_VERSION);
    std::printf("%-28s %8s   %-36s %8s   %s\n", "C ABI", "ms", "OpenCV", "ms", "ours / OpenCV time");
    auto print = [](const char* ours, const char* theirs, pair_ms t) {
        std::printf("%-28s %8.2f   %-36s %8.2f   %.2f\n", ours, t.ours, theirs, t.theirs, t.ours / t.theirs);
    };
    print("bc_undistort_map_f32", "initUndistortRectifyMap CV_32FC1",
          best_pair([&] { bc_undistort_map_f32(&cam, nullptr, W, H, mx.data(), my.data(), n); },
                    [&] { cv::initUndistortRectifyMap(k, d, cv::Mat(), k, cv::Size(W, H), CV_32FC1, cv_x, cv_y); }));
    print("bc_undistort_map_fixed", "initUndistortRectifyMap CV_16SC2",
          best_pair([&] { bc_undistort_map_fixed(&cam, nullptr, W, H, xy.data(), frac.data(), n); },
                    [&] { cv::initUndistortRectifyMap(k, d, cv::Mat(), k, cv::Size(W, H), CV_16SC2, cv_xy, cv_frac); }));
    // The TI LDC mesh (8-pixel blocks) of the same camera.
    const uint32_t step = 3;
    size_t mesh_len = 0;
    if (bc_mesh_size(W, H, step, BC_MESH_TI_LDC, &mesh_len, nullptr, nullptr) != BC_OK) {
        std::fprintf(stderr, "%s\n", bc_last_error_message());
        return 1;
    }
    std::vector<int16_t> mesh(mesh_len);
    double mesh_error = 0;
    if (bc_mesh_build(&cam, nullptr, W, H, step, BC_MESH_TI_LDC, mesh.data(), mesh_len, &mesh_error) != BC_OK) {
        std::fprintf(stderr, "%s\n", bc_last_error_message());
        return 1;
    }
    std::printf("\nremap, bilinear: ours / OpenCV's time for the same maps, and / OpenCV's fastest (float or fixed)\n");
    std::printf("%-6s %12s %8s   %10s %6s %8s   %10s %6s %8s   %10s %8s\n", "frame", "OpenCV float", "fixed",
                "ours float", "/same", "/fastest", "fixed", "/same", "/fastest", "mesh m=3", "/fastest");
    struct bound {
        double float_map, fixed_map, mesh, opencv_fastest;
    };
    std::vector<bound> bounds;
    for (int channels : {1, 3, 4}) {
        const int type = CV_8UC(channels);
        cv::Mat image(H, W, type), out(H, W, type);
        cv::randu(image, cv::Scalar::all(0), cv::Scalar::all(256));
        bc_image src = {image.data, uint32_t(W), uint32_t(H), image.step[0], uint32_t(channels), BC_PIXEL_U8};
        bc_image dst = {out.data, uint32_t(W), uint32_t(H), out.step[0], uint32_t(channels), BC_PIXEL_U8};
        const pair_ms by_float = best_pair([&] { bc_remap(&src, mx.data(), my.data(), 0, &dst, nullptr); },
                                           [&] { cv::remap(image, out, cv_x, cv_y, cv::INTER_LINEAR); });
        const pair_ms by_fixed = best_pair([&] { bc_remap_fixed(&src, xy.data(), frac.data(), 0, &dst, nullptr); },
                                           [&] { cv::remap(image, out, cv_xy, cv_frac, cv::INTER_LINEAR); });
        const pair_ms by_mesh =
            best_pair([&] { bc_remap_mesh(&src, mesh.data(), mesh_len, BC_MESH_TI_LDC, step, &dst, nullptr); },
                      [&] { cv::remap(image, out, cv_xy, cv_frac, cv::INTER_LINEAR); });
        const double fastest = std::fmin(std::fmin(by_float.theirs, by_fixed.theirs), by_mesh.theirs);
        // The memory bound of each map: copy the frame, then read the map.
        volatile uint64_t sink = 0;
        const double copy = best_of([&] { std::memcpy(out.data, image.data, n * channels); });
        const double read_float = best_of([&] {
            sink = sink + read_all(mx.data(), n * sizeof(float)) + read_all(my.data(), n * sizeof(float));
        });
        const double read_fixed = best_of([&] {
            sink = sink + read_all(xy.data(), 2 * n * sizeof(int16_t)) + read_all(frac.data(), n * sizeof(uint16_t));
        });
        bounds.push_back({copy + read_float, copy + read_fixed, copy, fastest});
        std::printf("%-6s %12.2f %8.2f   %10.2f %6.2f %8.2f   %10.2f %6.2f %8.2f   %10.2f %8.2f\n",
                    channels == 1 ? "gray" : channels == 3 ? "RGB" : "RGBA", by_float.theirs,
                    std::fmin(by_fixed.theirs, by_mesh.theirs), by_float.ours, by_float.ours / by_float.theirs,
                    by_float.ours / fastest, by_fixed.ours, by_fixed.ours / by_fixed.theirs, by_fixed.ours / fastest,
                    by_mesh.ours, by_mesh.ours / fastest);
    }
    std::printf("\nmemory bound (copy the frame + read the map, ms, best of 25 each), and half OpenCV's fastest"
                " (issue 18's 2x)\n");
    std::printf("%-6s %12s %8s %8s   %16s\n", "frame", "float map", "fixed", "mesh", "OpenCV fastest/2");
    const char* names[] = {"gray", "RGB", "RGBA"};
    for (size_t i = 0; i < bounds.size(); ++i) {
        std::printf("%-6s %12.2f %8.2f %8.2f   %16.2f\n", names[i], bounds[i].float_map, bounds[i].fixed_map,
                    bounds[i].mesh, 0.5 * bounds[i].opencv_fastest);
    }
    return 0;
}
