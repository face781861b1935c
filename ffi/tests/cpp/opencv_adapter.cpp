// The OpenCV adapter (include/brown_conrady_opencv.hpp) against OpenCV itself: K and D both
// ways, initUndistortRectifyMap with R and newK in both map types, remap of 8-bit, 16-bit
// and float images through either library's maps, views of ROIs without copies. Run by
// ffi/tests/c_programs.rs where OpenCV's headers are installed. Prints "N passed, M failed".
#include <cmath>
#include <cstdio>

#include <opencv2/calib3d.hpp>

#include "brown_conrady_opencv.hpp"

#include "../c/expect.h"

// Largest absolute difference, and the share of entries that differ at all.
static double max_abs(const cv::Mat& a, const cv::Mat& b) { return cv::norm(a, b, cv::NORM_INF); }
static double share_differing(const cv::Mat& a, const cv::Mat& b) {
    cv::Mat diff;
    cv::compare(a.reshape(1), b.reshape(1), diff, cv::CMP_NE);
    return double(cv::countNonZero(diff)) / double(diff.total());
}

int main() {
    const cv::Size size(320, 240);
    const cv::Mat K = (cv::Mat_<double>(3, 3) << 260.0, 0, 161.3, 0, 262.0, 118.4, 0, 0, 1);
    const cv::Mat D = (cv::Mat_<double>(1, 5) << -0.31, 0.11, 0.0012, -0.0007, -0.018);

    // K and D both ways, as a row or a column, double or float.
    const bc::camera cam = bc::cv_adapter::camera_from(K, D);
    EXPECT(cam.raw().k1 == -0.31 && cam.raw().p1 == 0.0012 && cam.raw().k3 == -0.018 && cam.raw().cx == 161.3);
    cv::Mat D_col, D_f32;
    D.reshape(1, 5).copyTo(D_col);
    D.convertTo(D_f32, CV_32F);
    EXPECT(bc::cv_adapter::camera_from(K, D_col).raw().p2 == -0.0007);
    EXPECT(std::fabs(bc::cv_adapter::camera_from(K, D_f32).raw().k2 - 0.11) < 1e-7);
    cv::Mat K2, D2;
    bc::cv_adapter::to_opencv(cam, K2, D2);
    EXPECT(max_abs(K, K2) == 0 && max_abs(D, D2) == 0);
    const cv::Mat rational = (cv::Mat_<double>(1, 8) << -0.31, 0.11, 0, 0, 0, 0.5, 0, 0);
    try {
        bc::cv_adapter::camera_from(K, rational);
        EXPECT(false);
    } catch (const bc::error& e) {
        EXPECT(e.status() == BC_INVALID_ARGUMENT);
    }

    // initUndistortRectifyMap with a rotation and a new camera matrix.
    cv::Mat R;
    cv::Rodrigues(cv::Vec3d(0.02, -0.03, 0.01), R);
    const cv::Mat newK = cv::getOptimalNewCameraMatrix(K, D, size, 0.5);
    const bc::camera view = bc::cv_adapter::intrinsics_from(newK);
    cv::Mat cv_x, cv_y, bc_x, bc_y;
    cv::initUndistortRectifyMap(K, D, R, newK, size, CV_32FC1, cv_x, cv_y);
    bc::cv_adapter::init_undistort_rectify_map(cam, R, &view, size, CV_32FC1, bc_x, bc_y);
    const double float_gap = std::fmax(max_abs(cv_x, bc_x), max_abs(cv_y, bc_y));
    std::printf("float maps: largest difference from OpenCV %.2g px\n", float_gap);
    EXPECT(float_gap < 1e-3);
    cv::Mat cv_xy, cv_frac, bc_xy, bc_frac;
    cv::initUndistortRectifyMap(K, D, R, newK, size, CV_16SC2, cv_xy, cv_frac);
    bc::cv_adapter::init_undistort_rectify_map(cam, R, &view, size, CV_16SC2, bc_xy, bc_frac);
    const double fixed_share = std::fmax(share_differing(cv_xy, bc_xy), share_differing(cv_frac, bc_frac));
    std::printf("fixed maps: %.3g%% of entries differ from OpenCV's\n", 100 * fixed_share);
    EXPECT(fixed_share < 1e-3);

    // A reused map is not reallocated.
    const uchar* before = bc_x.data;
    bc::cv_adapter::init_undistort_rectify_map(cam, cv::Mat(), nullptr, size, CV_32FC1, bc_x, bc_y);
    EXPECT(bc_x.data == before);

    // Remap: through the same fixed maps both libraries sample the same positions.
    cv::Mat image(size, CV_8UC3);
    cv::randu(image, cv::Scalar::all(0), cv::Scalar::all(256));
    cv::GaussianBlur(image, image, cv::Size(5, 5), 1.2);
    cv::Mat by_cv, by_bc;
    cv::remap(image, by_cv, cv_xy, cv_frac, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
    bc::cv_adapter::remap(image, by_bc, cv_xy, cv_frac);
    std::printf("8-bit remap through fixed maps: largest difference %g levels\n", max_abs(by_cv, by_bc));
    EXPECT(max_abs(by_cv, by_bc) <= 1);
    cv::remap(image, by_cv, cv_xy, cv_frac, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    bc::cv_adapter::remap(image, by_bc, cv_xy, cv_frac, cv::INTER_LINEAR, cv::BORDER_REPLICATE, cv::Scalar(), 0);
    EXPECT(max_abs(by_cv, by_bc) <= 1);
    // Float maps: OpenCV quantizes them to 1/32 px, the library does not.
    cv::remap(image, by_cv, bc_x, bc_y, cv::INTER_LINEAR);
    bc::cv_adapter::remap(image, by_bc, bc_x, bc_y);
    cv::Mat diff;
    cv::absdiff(by_cv, by_bc, diff);
    std::printf("8-bit remap through float maps: mean difference %.3g levels\n", cv::mean(diff.reshape(1))[0]);
    EXPECT(cv::mean(diff.reshape(1))[0] < 0.5);

    cv::Mat image16, image32, out_cv, out_bc;
    image.convertTo(image16, CV_16UC3, 257.0);
    image.convertTo(image32, CV_32FC3, 1.0 / 255);
    cv::remap(image16, out_cv, cv_xy, cv_frac, cv::INTER_LINEAR);
    bc::cv_adapter::remap(image16, out_bc, cv_xy, cv_frac);
    EXPECT(out_bc.type() == CV_16UC3 && max_abs(out_cv, out_bc) <= 1);
    cv::remap(image32, out_cv, cv_xy, cv_frac, cv::INTER_LINEAR);
    bc::cv_adapter::remap(image32, out_bc, cv_xy, cv_frac);
    EXPECT(out_bc.type() == CV_32FC3 && max_abs(out_cv, out_bc) < 1e-4);

    // Views of an ROI: its own memory and row step, no copy; the same pixels as a copy.
    cv::Mat big(300, 400, CV_8UC3, cv::Scalar(7, 8, 9));
    image.copyTo(big(cv::Rect(30, 40, size.width, size.height)));
    const cv::Mat roi = big(cv::Rect(30, 40, size.width, size.height));
    const auto v = bc::cv_adapter::view<std::uint8_t>(roi);
    EXPECT(v.data == roi.ptr<std::uint8_t>() && v.stride == big.step[0] && v.channels == 3);
    cv::Mat from_roi, from_copy;
    bc::cv_adapter::remap(roi, from_roi, bc_x, bc_y);
    bc::cv_adapter::remap(image, from_copy, bc_x, bc_y);
    EXPECT(max_abs(from_roi, from_copy) == 0);
    cv::Mat out_roi = big(cv::Rect(0, 0, size.width, size.height));
    bc::remap(bc::cv_adapter::view<std::uint8_t>(image), bc::const_float_map_view{bc_x.ptr<float>(), bc_y.ptr<float>(), 320, 240, 0},
              bc::cv_adapter::view<std::uint8_t>(out_roi));
    EXPECT(max_abs(out_roi, from_copy) == 0);

    // Wrong types are errors, not reinterpretations.
    try {
        bc::cv_adapter::view<float>(image);
        EXPECT(false);
    } catch (const bc::error& e) {
        EXPECT(e.status() == BC_INVALID_ARGUMENT);
    }
    std::printf("%d passed, %d failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
