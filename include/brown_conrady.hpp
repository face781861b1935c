// brown-conrady for C++17: the C ABI of brown_conrady.h with exceptions and value types.
//
// Every failing status becomes a bc::error carrying the status and the library's message.
// Handles (the estimator, later) are owned by move-only RAII classes; cameras are values.
#ifndef BROWN_CONRADY_HPP
#define BROWN_CONRADY_HPP

#include <array>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "brown_conrady.h"

namespace bc {

/// A failed call: its status and the library's description.
class error : public std::runtime_error {
public:
    error(bc_status status, const std::string& what) : std::runtime_error(what), status_(status) {}
    bc_status status() const noexcept { return status_; }

private:
    bc_status status_;
};

/// Throws bc::error unless `status` is BC_OK.
inline void check(bc_status status) {
    if (status != BC_OK) {
        throw error(status, std::string(bc_status_string(status)) + ": " + bc_last_error_message());
    }
}

using point = std::array<double, 2>;

/// Which coefficient, in C++ spelling.
enum class coefficient { k1 = BC_K1, k2 = BC_K2, k3 = BC_K3, p1 = BC_P1, p2 = BC_P2 };

/// A validated camera (intrinsics and the five coefficients).
class camera {
public:
    /// Validates `c`; throws bc::error on NaN, infinity or a focal length not above zero.
    explicit camera(const bc_camera& c) : c_(c) { check(bc_camera_validate(&c_)); }

    /// A distortion-free camera from its horizontal field of view.
    static camera from_hfov(double hfov_deg, std::uint32_t width, std::uint32_t height, double cx, double cy) {
        bc_camera c{};
        check(bc_camera_from_hfov(hfov_deg, width, height, cx, cy, &c));
        return camera(c);
    }

    /// A camera from OpenCV's camera matrix K (row-major 3x3) and distortion vector D of n
    /// coefficients in OpenCV's order (n = 0, 4, 5 or 8; the rational terms must be zero).
    static camera from_opencv(const double K[9], const double* D, std::size_t n) {
        bc_camera c{};
        check(bc_camera_from_opencv(K, D, n, &c));
        return camera(c);
    }

    /// OpenCV's camera matrix K (row-major 3x3) and distortion vector D (k1, k2, p1, p2, k3).
    void to_opencv(double K[9], double D[5]) const { check(bc_camera_to_opencv(&c_, K, D)); }

    const bc_camera& raw() const noexcept { return c_; }

    /// This camera with the five coefficients drawn by the paper's procedure.
    camera sampled(std::uint32_t width, std::uint32_t height, double max_shift_px, std::uint64_t seed) const {
        bc_camera c = c_;
        check(bc_sample_distortion(&c, width, height, max_shift_px, seed));
        return camera(c);
    }

    /// Normalized fold radius (infinity when unbounded).
    double fold_radius() const {
        double r = 0;
        check(bc_fold_radius(&c_, &r));
        return r;
    }

    /// The adaptive range [lo, hi] of one coefficient for a budget at pixel (0, 0).
    std::array<double, 2> interval(coefficient which, std::uint32_t width, std::uint32_t height,
                                   double max_shift_px) const {
        std::array<double, 2> r{};
        check(bc_coefficient_interval(&c_, width, height, static_cast<bc_coefficient>(which), max_shift_px,
                                      &r[0], &r[1]));
        return r;
    }

    /// Ideal pixels to distorted pixels.
    std::vector<point> distort(const std::vector<point>& ideal) const {
        std::vector<point> out(ideal.size());
        check(bc_distort_points(&c_, flat(ideal), flat(out), ideal.size()));
        return out;
    }

    /// Distorted pixels to ideal pixels; throws bc::error if any point cannot be inverted.
    std::vector<point> undistort(const std::vector<point>& distorted) const {
        std::vector<point> out(distorted.size());
        check(bc_undistort_points(&c_, flat(distorted), flat(out), distorted.size()));
        return out;
    }

    /// Intrinsics for the undistorted image (OpenCV's getOptimalNewCameraMatrix, robust
    /// where the model folds): alpha 0 keeps only valid pixels, 1 every source pixel.
    camera optimal_new_camera(std::uint32_t width, std::uint32_t height, double alpha, bc_roi* valid_roi = nullptr) const {
        bc_camera out{};
        check(bc_optimal_new_camera(&c_, width, height, alpha, width, height, &out, valid_roi));
        return camera(out);
    }

    /// For each pixel of the undistorted image seen by `view` (this camera when omitted),
    /// where to sample this camera's image (OpenCV's initUndistortRectifyMap, CV_32FC1).
    struct map {
        std::uint32_t width, height;
        std::vector<float> x, y;
    };
    map undistort_map(std::uint32_t width, std::uint32_t height, const camera* view = nullptr) const {
        map m{width, height, std::vector<float>(std::size_t(width) * height), std::vector<float>(std::size_t(width) * height)};
        check(bc_undistort_map_f32(&c_, view ? &view->c_ : nullptr, width, height, m.x.data(), m.y.data(), m.x.size()));
        return m;
    }

private:
    static const double* flat(const std::vector<point>& v) { return v.empty() ? nullptr : v.front().data(); }
    static double* flat(std::vector<point>& v) { return v.empty() ? nullptr : v.front().data(); }

    bc_camera c_;
};

/// An 8-bit image with interleaved channels (1, 3 or 4) and no row padding.
struct image_u8 {
    std::uint32_t width = 0, height = 0, channels = 0;
    std::vector<std::uint8_t> pixels;
};

/// Remaps `src` through `m` (bilinear, black outside the source).
inline image_u8 remap(const image_u8& src, const camera::map& m) {
    image_u8 out{m.width, m.height, src.channels, std::vector<std::uint8_t>(std::size_t(m.width) * m.height * src.channels)};
    check(bc_remap_u8(src.pixels.data(), src.width, src.height, std::size_t(src.width) * src.channels, src.channels,
                      m.x.data(), m.y.data(), out.pixels.data(), out.width, out.height, std::size_t(out.width) * out.channels));
    return out;
}

}  // namespace bc

#endif  // BROWN_CONRADY_HPP
