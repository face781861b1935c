// The C ABI's maps and remap beside OpenCV's C++ calls on the same machine in the same run
// (issue 18's "maps through the C ABI" figure): 1920x1080, the benchmark camera of
// benches/points.rs (90 degree H-FOV, the strong lens), one thread for both. Prints the best
// of N runs of each, in ms, and the ratio (ours / OpenCV's time: below 1 is faster).
//
//   bash benches/c/run.sh        (builds the library, this program, and runs it)
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "brown_conrady.h"

template <typename F> static double best_ms(F&& f, int repeats = 15) {
    double best = 1e30;
    for (int i = 0; i < repeats; ++i) {
        auto t0 = std::chrono::steady_clock::now();
        f();
        auto t1 = std::chrono::steady_clock::now();
        best = std::fmin(best, std::chrono::duration<double, std::milli>(t1 - t0).count());
    }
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
    cv::Mat image(H, W, CV_8UC3), out(H, W, CV_8UC3);
    cv::randu(image, cv::Scalar::all(0), cv::Scalar::all(256));
    bc_image src = {image.data, uint32_t(W), uint32_t(H), image.step[0], 3, BC_PIXEL_U8};
    bc_image dst = {out.data, uint32_t(W), uint32_t(H), out.step[0], 3, BC_PIXEL_U8};
    // The same remap of a gray and of an RGBA frame.
    cv::Mat gray(H, W, CV_8UC1), gray_out(H, W, CV_8UC1), rgba(H, W, CV_8UC4), rgba_out(H, W, CV_8UC4);
    cv::randu(gray, cv::Scalar::all(0), cv::Scalar::all(256));
    cv::randu(rgba, cv::Scalar::all(0), cv::Scalar::all(256));
    bc_image gray_src = {gray.data, uint32_t(W), uint32_t(H), gray.step[0], 1, BC_PIXEL_U8};
    bc_image gray_dst = {gray_out.data, uint32_t(W), uint32_t(H), gray_out.step[0], 1, BC_PIXEL_U8};
    bc_image rgba_src = {rgba.data, uint32_t(W), uint32_t(H), rgba.step[0], 4, BC_PIXEL_U8};
    bc_image rgba_dst = {rgba_out.data, uint32_t(W), uint32_t(H), rgba_out.step[0], 4, BC_PIXEL_U8};

    struct row {
        const char *ours, *theirs;
        double a, b;
    } rows[] = {
        {"bc_undistort_map_f32", "initUndistortRectifyMap CV_32FC1",
         best_ms([&] { bc_undistort_map_f32(&cam, nullptr, W, H, mx.data(), my.data(), n); }),
         best_ms([&] { cv::initUndistortRectifyMap(k, d, cv::Mat(), k, cv::Size(W, H), CV_32FC1, cv_x, cv_y); })},
        {"bc_undistort_map_fixed", "initUndistortRectifyMap CV_16SC2",
         best_ms([&] { bc_undistort_map_fixed(&cam, nullptr, W, H, xy.data(), frac.data(), n); }),
         best_ms([&] { cv::initUndistortRectifyMap(k, d, cv::Mat(), k, cv::Size(W, H), CV_16SC2, cv_xy, cv_frac); })},
        {"bc_remap, float maps", "remap INTER_LINEAR, float maps",
         best_ms([&] { bc_remap(&src, mx.data(), my.data(), 0, &dst, nullptr); }),
         best_ms([&] { cv::remap(image, out, cv_x, cv_y, cv::INTER_LINEAR); })},
        {"bc_remap_fixed", "remap INTER_LINEAR, fixed maps",
         best_ms([&] { bc_remap_fixed(&src, xy.data(), frac.data(), 0, &dst, nullptr); }),
         best_ms([&] { cv::remap(image, out, cv_xy, cv_frac, cv::INTER_LINEAR); })},
        {"bc_remap, float, gray", "remap INTER_LINEAR, float, gray",
         best_ms([&] { bc_remap(&gray_src, mx.data(), my.data(), 0, &gray_dst, nullptr); }),
         best_ms([&] { cv::remap(gray, gray_out, cv_x, cv_y, cv::INTER_LINEAR); })},
        {"bc_remap, float, RGBA", "remap INTER_LINEAR, float, RGBA",
         best_ms([&] { bc_remap(&rgba_src, mx.data(), my.data(), 0, &rgba_dst, nullptr); }),
         best_ms([&] { cv::remap(rgba, rgba_out, cv_x, cv_y, cv::INTER_LINEAR); })},
    };
    std::printf("1920x1080 RGB (and gray, RGBA where named), one thread, best of 15; OpenCV %s (C++)\n",
                CV_VERSION);
    std::printf("%-28s %8s   %-36s %8s   %s\n", "C ABI", "ms", "OpenCV", "ms", "ours / OpenCV time");
    for (const row& r : rows) {
        std::printf("%-28s %8.2f   %-36s %8.2f   %.2f\n", r.ours, r.a, r.theirs, r.b, r.a / r.b);
    }
    return 0;
}
