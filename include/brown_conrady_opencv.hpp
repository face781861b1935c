/**
 * @file brown_conrady_opencv.hpp
 * @brief Optional, header-only glue between OpenCV and brown_conrady.hpp.
 *
 * Include it only where OpenCV is (core and imgproc headers); the library itself does not
 * depend on OpenCV. It goes between cv::Mat K and D and bc::camera, views cv::Mat images and
 * maps without copying them (row padding and ROIs included), and fills cv::Mat maps the way
 * cv::initUndistortRectifyMap does, so that either remap (OpenCV's or the library's) can
 * use them.
 */
#ifndef BROWN_CONRADY_OPENCV_HPP
#define BROWN_CONRADY_OPENCV_HPP

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "brown_conrady.hpp"

namespace bc {
namespace cv_adapter {

/// A camera from OpenCV's camera matrix K (3x3) and distortion vector D (4, 5 or 8
/// coefficients in OpenCV's order k1, k2, p1, p2[, k3[, k4, k5, k6]], the rational terms
/// zero; empty for none), of any floating type and shape (row or column).
inline camera camera_from(const cv::Mat& K, const cv::Mat& D) {
    if (K.rows != 3 || K.cols != 3 || K.channels() != 1) {
        throw error(BC_INVALID_ARGUMENT, "K must be a 3x3 single-channel matrix");
    }
    if (!D.empty() && D.rows != 1 && D.cols != 1) {
        throw error(BC_INVALID_ARGUMENT, "D must be a row or column vector");
    }
    cv::Mat k, d;
    K.convertTo(k, CV_64F);
    if (!D.empty()) D.reshape(1, 1).convertTo(d, CV_64F);
    const double* kp = k.ptr<double>();
    const double kk[9] = {kp[0], kp[1], kp[2], k.at<double>(1, 0), k.at<double>(1, 1), k.at<double>(1, 2),
                          k.at<double>(2, 0), k.at<double>(2, 1), k.at<double>(2, 2)};
    return camera::from_opencv(kk, d.empty() ? nullptr : d.ptr<double>(), d.empty() ? 0 : d.total());
}

/// OpenCV's K (3x3 CV_64F) and D (1x5 CV_64F: k1, k2, p1, p2, k3) of a camera.
inline void to_opencv(const camera& cam, cv::Mat& K, cv::Mat& D) {
    double k[9], d[5];
    cam.to_opencv(k, d);
    cv::Mat(3, 3, CV_64F, k).copyTo(K);
    cv::Mat(1, 5, CV_64F, d).copyTo(D);
}

namespace detail {
template <typename T> int depth_of();
template <> inline int depth_of<std::uint8_t>() { return CV_8U; }
template <> inline int depth_of<std::uint16_t>() { return CV_16U; }
template <> inline int depth_of<float>() { return CV_32F; }

inline void require(bool ok, const char* what) {
    if (!ok) throw error(BC_INVALID_ARGUMENT, what);
}

/// The rotation R as 9 doubles, or null when R is empty.
inline const double* rotation(const cv::Mat& R, double (&out)[9]) {
    if (R.empty()) return nullptr;
    require(R.rows == 3 && R.cols == 3 && R.channels() == 1, "R must be a 3x3 single-channel matrix");
    cv::Mat r;
    R.convertTo(r, CV_64F);
    for (int i = 0; i < 9; ++i) out[i] = r.at<double>(i / 3, i % 3);
    return out;
}
}  // namespace detail

/// A read-only view of a cv::Mat of T samples (CV_8U, CV_16U or CV_32F; 1, 3 or 4 channels):
/// its own memory, rows step bytes apart; no copy.
template <typename T> const_image_view<T> view(const cv::Mat& m) {
    detail::require(m.depth() == detail::depth_of<T>(), "the cv::Mat's depth is not the view's sample type");
    detail::require(m.dims == 2, "the cv::Mat must be two-dimensional");
    return const_image_view<T>(m.ptr<T>(), std::uint32_t(m.cols), std::uint32_t(m.rows), std::uint32_t(m.channels()),
                               m.step[0]);
}

/// A writable view of a cv::Mat of T samples.
template <typename T> image_view<T> view(cv::Mat& m) {
    detail::require(m.depth() == detail::depth_of<T>(), "the cv::Mat's depth is not the view's sample type");
    detail::require(m.dims == 2, "the cv::Mat must be two-dimensional");
    return image_view<T>(m.ptr<T>(), std::uint32_t(m.cols), std::uint32_t(m.rows), std::uint32_t(m.channels()),
                         m.step[0]);
}

/// cv::initUndistortRectifyMap(K, D, R, newK, size, m1type, map1, map2) with the library's
/// model: `R` may be empty (no rotation), `new_cam` null (cam's intrinsics). m1type
/// CV_32FC1 gives map1 = x and map2 = y; CV_16SC2 gives map1 = integer xy and map2 = CV_16UC1
/// fractions. The maps are (re)created only when their size or type differs, so a loop that
/// reuses them does not allocate.
inline void init_undistort_rectify_map(const camera& cam, const cv::Mat& R, const camera* new_cam, cv::Size size,
                                       int m1type, cv::Mat& map1, cv::Mat& map2) {
    double r[9];
    const double* rot = detail::rotation(R, r);
    detail::require(size.width > 0 && size.height > 0, "size must be positive");
    const auto w = std::uint32_t(size.width), h = std::uint32_t(size.height);
    if (m1type == CV_32FC1) {
        map1.create(size, CV_32FC1);
        map2.create(size, CV_32FC1);
        detail::require(map1.step[0] == map2.step[0], "map1 and map2 have different row steps");
        cam.undistort_map(float_map_view{map1.ptr<float>(), map2.ptr<float>(), w, h, map1.step[0] / sizeof(float)},
                          new_cam, rot);
    } else if (m1type == CV_16SC2) {
        map1.create(size, CV_16SC2);
        map2.create(size, CV_16UC1);
        detail::require(map1.step[0] == 2 * map2.step[0], "map1 and map2 have inconsistent row steps");
        cam.undistort_map(
            fixed_map_view{map1.ptr<std::int16_t>(), map2.ptr<std::uint16_t>(), w, h, map2.step[0] / sizeof(std::uint16_t)},
            new_cam, rot);
    } else {
        throw error(BC_INVALID_ARGUMENT, "m1type must be CV_32FC1 or CV_16SC2");
    }
}

/// The camera of cv::Mat K: new_cam for init_undistort_rectify_map from a cv::Mat newK.
inline camera intrinsics_from(const cv::Mat& newK) { return camera_from(newK, cv::Mat()); }

/// cv::remap(src, dst, map1, map2, interpolation, border_mode, border_value) done by the
/// library on `threads` threads (0: one per core): maps as init_undistort_rectify_map makes
/// them (CV_32FC1 pair or CV_16SC2 + CV_16UC1); INTER_NEAREST or INTER_LINEAR;
/// BORDER_CONSTANT (the scalar's first value in every channel) or BORDER_REPLICATE. dst is
/// (re)created with the maps' size and src's type.
inline void remap(const cv::Mat& src, cv::Mat& dst, const cv::Mat& map1, const cv::Mat& map2,
                  int interpolation = cv::INTER_LINEAR, int border_mode = cv::BORDER_CONSTANT,
                  const cv::Scalar& border_value = cv::Scalar(), std::uint32_t threads = 1) {
    detail::require(map1.size() == map2.size(), "map1 and map2 differ in size");
    detail::require(src.data != dst.data || dst.empty(), "remap cannot work in place");
    remap_options options;
    options.threads(threads);
    if (interpolation == cv::INTER_NEAREST) {
        options.nearest();
    } else {
        detail::require(interpolation == cv::INTER_LINEAR, "interpolation must be INTER_NEAREST or INTER_LINEAR");
    }
    if (border_mode == cv::BORDER_REPLICATE) {
        options.border_replicate();
    } else {
        detail::require(border_mode == cv::BORDER_CONSTANT, "border_mode must be BORDER_CONSTANT or BORDER_REPLICATE");
        options.border_constant(border_value[0]);
    }
    dst.create(map1.size(), src.type());
    const auto w = std::uint32_t(map1.cols), h = std::uint32_t(map1.rows);
    auto run = [&](auto sample) {
        using T = decltype(sample);
        if (map1.type() == CV_32FC1 && map2.type() == CV_32FC1) {
            detail::require(map1.step[0] == map2.step[0], "map1 and map2 have different row steps");
            bc::remap(view<T>(src), const_float_map_view{map1.ptr<float>(), map2.ptr<float>(), w, h, map1.step[0] / sizeof(float)},
                      view<T>(dst), options);
        } else if (map1.type() == CV_16SC2 && map2.type() == CV_16UC1) {
            detail::require(map1.step[0] == 2 * map2.step[0], "map1 and map2 have inconsistent row steps");
            bc::remap(view<T>(src),
                      const_fixed_map_view{map1.ptr<std::int16_t>(), map2.ptr<std::uint16_t>(), w, h,
                                           map2.step[0] / sizeof(std::uint16_t)},
                      view<T>(dst), options);
        } else {
            throw error(BC_INVALID_ARGUMENT, "maps must be two CV_32FC1 or CV_16SC2 + CV_16UC1");
        }
    };
    switch (src.depth()) {
        case CV_8U: run(std::uint8_t{}); break;
        case CV_16U: run(std::uint16_t{}); break;
        case CV_32F: run(float{}); break;
        default: throw error(BC_INVALID_ARGUMENT, "src must be CV_8U, CV_16U or CV_32F");
    }
}

}  // namespace cv_adapter
}  // namespace bc

#endif  // BROWN_CONRADY_OPENCV_HPP
