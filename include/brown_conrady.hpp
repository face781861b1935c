/**
 * @file brown_conrady.hpp
 * @brief brown-conrady for C++17: the C ABI of brown_conrady.h with exceptions, value types
 * and views.
 *
 * Every failing status becomes a bc::error carrying the status and the library's message.
 * Cameras are values; the estimator is a move-only RAII handle. Images and maps are views
 * (pointer, size, stride) of the caller's memory, so a cv::Mat's data is used without a
 * copy (brown_conrady_opencv.hpp does that for you) and the calls that take views never
 * allocate. Thread safety is the C library's: every call is reentrant, a bc::estimator may
 * be used from many threads at once.
 */
#ifndef BROWN_CONRADY_HPP
#define BROWN_CONRADY_HPP

#include <array>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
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

/// The bc_pixel_type of a sample type: uint8_t, uint16_t or float.
template <typename T> struct pixel_type_of;
template <> struct pixel_type_of<std::uint8_t> { static constexpr std::uint32_t value = BC_PIXEL_U8; };
template <> struct pixel_type_of<std::uint16_t> { static constexpr std::uint32_t value = BC_PIXEL_U16; };
template <> struct pixel_type_of<float> { static constexpr std::uint32_t value = BC_PIXEL_F32; };

/// A view of an image in the caller's memory: rows of width * channels samples of T, stride
/// bytes apart (a cv::Mat's data, cols, rows, step and channels()). T is const-qualified
/// for a source (const_image_view). Nothing is copied or owned.
template <typename T> struct image_view {
    T* data = nullptr;
    std::uint32_t width = 0, height = 0;
    std::size_t stride = 0;  ///< bytes from one row to the next
    std::uint32_t channels = 1;

    image_view() = default;
    /// `stride` 0 means packed rows (width * channels samples).
    image_view(T* data_, std::uint32_t width_, std::uint32_t height_, std::uint32_t channels_ = 1,
               std::size_t stride_ = 0)
        : data(data_), width(width_), height(height_),
          stride(stride_ ? stride_ : std::size_t(width_) * channels_ * sizeof(T)), channels(channels_) {}
    /// A mutable view converts to a read-only one.
    template <typename U, typename = std::enable_if_t<std::is_same<const U, T>::value>>
    image_view(const image_view<U>& v) : data(v.data), width(v.width), height(v.height), stride(v.stride), channels(v.channels) {}

    /// The C description of this view.
    bc_image raw() const noexcept {
        bc_image r{};
        r.data = const_cast<void*>(static_cast<const void*>(data));
        r.width = width;
        r.height = height;
        r.stride = stride;
        r.channels = channels;
        r.pixel_type = pixel_type_of<std::remove_const_t<T>>::value;
        return r;
    }
};
template <typename T> using const_image_view = image_view<const T>;

namespace detail {
/// Entries a map of width x height spans with rows `stride` apart (0: the width).
inline std::size_t map_entries(std::uint32_t width, std::uint32_t height, std::size_t stride) noexcept {
    return width && height ? (std::size_t(height) - 1) * (stride ? stride : width) + width : 0;
}
}  // namespace detail

/// A float map pair (OpenCV's CV_32FC1 map1/map2) in the caller's memory: entry
/// v * stride + u of x and y is pixel (u, v)'s; stride counts entries (0: the width).
template <typename F> struct basic_float_map_view {
    F* x = nullptr;
    F* y = nullptr;
    std::uint32_t width = 0, height = 0;
    std::size_t stride = 0;
    /// Entries one plane spans: (height - 1) * stride + width.
    std::size_t entries() const noexcept { return detail::map_entries(width, height, stride); }
};
using float_map_view = basic_float_map_view<float>;
using const_float_map_view = basic_float_map_view<const float>;

/// OpenCV's fixed-point map pair (CV_16SC2 xy and CV_16UC1 frac) in the caller's memory;
/// stride counts pixels (0: the width), so xy holds two values per pixel.
template <typename I, typename U> struct basic_fixed_map_view {
    I* xy = nullptr;
    U* frac = nullptr;
    std::uint32_t width = 0, height = 0;
    std::size_t stride = 0;
    /// Pixels one map spans (xy holds two values per pixel).
    std::size_t entries() const noexcept { return detail::map_entries(width, height, stride); }
};
using fixed_map_view = basic_fixed_map_view<std::int16_t, std::uint16_t>;
using const_fixed_map_view = basic_fixed_map_view<const std::int16_t, const std::uint16_t>;

/// A filled mesh table (bc_mesh_build): `len` elements of the format's type (float for
/// BC_MESH_F32, int16_t for BC_MESH_TI_LDC, uint32_t for BC_MESH_DW100).
struct mesh_view {
    const void* table = nullptr;
    std::size_t len = 0;
    bc_mesh_format format = BC_MESH_F32;
    std::uint32_t step_log2 = 4;
};

/// Remap sampling: bilinear, constant border 0, one thread unless changed.
struct remap_options {
    bc_remap_options raw;
    remap_options() { check(bc_remap_options_default(&raw)); }
    remap_options& nearest() { raw.interpolation = BC_INTER_NEAREST; return *this; }
    remap_options& bilinear() { raw.interpolation = BC_INTER_LINEAR; return *this; }
    remap_options& border_constant(double value) { raw.border = BC_BORDER_CONSTANT; raw.border_value = value; return *this; }
    remap_options& border_replicate() { raw.border = BC_BORDER_REPLICATE; return *this; }
    /// 0: one per available core.
    remap_options& threads(std::uint32_t n) { raw.threads = n; return *this; }
};

/// How the refinement looks for lines (bc_refine_options), from the library's defaults.
struct refine_options {
    bc_refine_options raw;
    refine_options() { check(bc_refine_options_default(&raw)); }
};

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

    /// The horizontal field of view in degrees for an image `width` pixels wide.
    double hfov(std::uint32_t width) const {
        double d = 0;
        check(bc_camera_hfov(&c_, width, &d));
        return d;
    }

    /// Normalized radius of the disk on which the model is one-to-one (infinity when unbounded).
    double valid_radius() const {
        double r = 0;
        check(bc_valid_radius(&c_, &r));
        return r;
    }

    /// Whether the ideal pixel (u, v) lies in the valid domain.
    bool is_valid_pixel(double u, double v) const {
        bool valid = false;
        check(bc_is_valid_pixel(&c_, u, v, &valid));
        return valid;
    }

    /// Whether every pixel of a distorted width x height image can be undistorted.
    bool image_in_domain(std::uint32_t width, std::uint32_t height) const {
        bool inside = false;
        check(bc_image_in_domain(&c_, width, height, &inside));
        return inside;
    }

    /// Distorts n ideal pixels (x, y interleaved) into `out` (which may be `in`); no allocation.
    void distort(const double* in, double* out, std::size_t n) const { check(bc_distort_points(&c_, in, out, n)); }
    /// Undistorts n distorted pixels into `out` (which may be `in`); no allocation.
    void undistort(const double* in, double* out, std::size_t n) const { check(bc_undistort_points(&c_, in, out, n)); }

    /// initUndistortRectifyMap into the caller's float maps: for each pixel of the
    /// undistorted output seen by `view` (this camera's intrinsics when null) after the
    /// rectifying rotation R (9 doubles, row-major; null: none), where to sample this
    /// camera's image. Evaluated in f32; no allocation.
    void undistort_map(const float_map_view& out, const camera* view = nullptr, const double* R = nullptr) const {
        check(bc_undistort_rectify_map_f32(&c_, R, view ? &view->c_ : nullptr, out.width, out.height, out.x, out.y,
                                           out.stride, out.entries()));
    }

    /// The same map in OpenCV's fixed-point form (CV_16SC2 + CV_16UC1) for cv::remap or
    /// bc::remap; no allocation.
    void undistort_map(const fixed_map_view& out, const camera* view = nullptr, const double* R = nullptr) const {
        check(bc_undistort_rectify_map_fixed(&c_, R, view ? &view->c_ : nullptr, out.width, out.height, out.xy,
                                             out.frac, out.stride, out.entries()));
    }

    /// For each pixel of this camera's distorted image, where to sample a pinhole image seen by
    /// `source` (this camera's intrinsics when null) after R: remapping renders what this
    /// camera would see. Returns the pixels that cannot be undistorted (they get NaN).
    std::size_t distort_map(const float_map_view& out, const camera* source = nullptr, const double* R = nullptr) const {
        std::size_t unmapped = 0;
        check(bc_distort_map_f32(&c_, R, source ? &source->c_ : nullptr, out.width, out.height, out.x, out.y,
                                 out.stride, out.entries(), &unmapped));
        return unmapped;
    }

    /// Elements of the mesh table for the undistorted width x height output (bc_mesh_size).
    static std::size_t mesh_size(std::uint32_t width, std::uint32_t height, std::uint32_t step_log2, bc_mesh_format format) {
        std::size_t n = 0;
        check(bc_mesh_size(width, height, step_log2, format, &n, nullptr, nullptr));
        return n;
    }

    /// Fills `table` (`len` elements of the format's type) with the mesh for the undistorted
    /// width x height output seen by `view`; returns the largest distance, in pixels, between
    /// the interpolated mesh and the exact map.
    double build_mesh(std::uint32_t width, std::uint32_t height, std::uint32_t step_log2, bc_mesh_format format,
                      void* table, std::size_t len, const camera* view = nullptr) const {
        double max_error = 0;
        check(bc_mesh_build(&c_, view ? &view->c_ : nullptr, width, height, step_log2, format, table, len, &max_error));
        return max_error;
    }

    /// Refines this camera, a first estimate for an 8-bit photo, with the photo's straight
    /// lines. Where the lines do not suffice the answer is this camera and `report` (if
    /// given) says why.
    camera refined(const_image_view<std::uint8_t> photo, const refine_options& options = refine_options(),
                   bc_refine_report* report = nullptr) const {
        bc_camera out{};
        check(bc_refine_u8(&c_, photo.data, photo.width, photo.height, photo.stride, photo.channels, &options.raw, &out,
                           report));
        return camera(out);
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

/// Remaps `src` into `dst` through float maps: dst(u, v) = src(map.x[i], map.y[i]),
/// i = v * map.stride + u. Same sample type (uint8_t, uint16_t or float) and channels; no
/// allocation.
template <typename S, typename T, typename F>
void remap(image_view<S> src, const basic_float_map_view<F>& map, image_view<T> dst,
           const remap_options& options = remap_options()) {
    static_assert(std::is_same<std::remove_const_t<S>, T>::value, "src and dst must hold the same sample type");
    const bc_image s = src.raw(), d = dst.raw();
    check(bc_remap(&s, map.x, map.y, map.stride, &d, &options.raw));
}

/// Remaps through OpenCV's fixed-point map pair.
template <typename S, typename T, typename I, typename U>
void remap(image_view<S> src, const basic_fixed_map_view<I, U>& map, image_view<T> dst,
           const remap_options& options = remap_options()) {
    static_assert(std::is_same<std::remove_const_t<S>, T>::value, "src and dst must hold the same sample type");
    const bc_image s = src.raw(), d = dst.raw();
    check(bc_remap_fixed(&s, map.xy, map.frac, map.stride, &d, &options.raw));
}

/// Remaps straight from a mesh table whose grid covers dst (no dense map in memory).
template <typename S, typename T>
void remap(image_view<S> src, const mesh_view& mesh, image_view<T> dst, const remap_options& options = remap_options()) {
    static_assert(std::is_same<std::remove_const_t<S>, T>::value, "src and dst must hold the same sample type");
    const bc_image s = src.raw(), d = dst.raw();
    check(bc_remap_mesh(&s, mesh.table, mesh.len, mesh.format, mesh.step_log2, &d, &options.raw));
}

#if defined(BC_FEATURE_ONNX)
/// The network that predicts a photo's camera (bc_estimator), owned: move-only, freed on
/// destruction. One estimator may be used from many threads at once.
class estimator {
public:
    /// Loads the model at `path`, or the model built into the library when null.
    explicit estimator(const char* path = nullptr) { check(bc_estimator_new(path, &e_)); }
    estimator(const estimator&) = delete;
    estimator& operator=(const estimator&) = delete;
    estimator(estimator&& other) noexcept : e_(std::exchange(other.e_, nullptr)) {}
    estimator& operator=(estimator&& other) noexcept {
        if (this != &other) {
            bc_estimator_free(e_);
            e_ = std::exchange(other.e_, nullptr);
        }
        return *this;
    }
    ~estimator() { bc_estimator_free(e_); }

    /// Whether the model predicts its own uncertainty.
    bool has_uncertainty() const noexcept { return bc_estimator_has_uncertainty(e_) == 1; }

    /// The network's camera for an 8-bit photo (1, 3 or 4 channels).
    camera estimate(const_image_view<std::uint8_t> photo) const {
        bc_camera out{};
        check(bc_estimator_estimate_u8(e_, photo.data, photo.width, photo.height, photo.stride, photo.channels, &out));
        return camera(out);
    }

    /// The network's camera and its standard deviations (H-FOV in radians, k1, k2, k3, p1,
    /// p2, cx / width, cy / height; NaN where the model does not say).
    std::pair<camera, std::array<double, 8>> estimate_with_sigma(const_image_view<std::uint8_t> photo) const {
        bc_camera out{};
        std::array<double, 8> sigma{};
        check(bc_estimator_estimate_sigma_u8(e_, photo.data, photo.width, photo.height, photo.stride, photo.channels,
                                             &out, sigma.data()));
        return {camera(out), sigma};
    }

    /// Whether estimates read the photo's lines through a lens head (the built-in model's do).
    bool has_lens_head() const noexcept { return bc_estimator_has_lens_head(e_) == 1; }

    /// The network's camera and the error to expect of its distortion at the image corners, a
    /// fraction of the width (NaN without a lens head).
    std::pair<camera, double> estimate_with_error(const_image_view<std::uint8_t> photo) const {
        bc_camera out{};
        double expected_error = 0.0;
        check(bc_estimator_estimate_error_u8(e_, photo.data, photo.width, photo.height, photo.stride, photo.channels,
                                             &out, &expected_error));
        return {camera(out), expected_error};
    }

    /// The network's camera refined with the photo's straight lines.
    camera estimate_refined(const_image_view<std::uint8_t> photo, const refine_options& options = refine_options(),
                            bc_refine_report* report = nullptr) const {
        bc_camera out{};
        check(bc_estimator_estimate_refined_u8(e_, photo.data, photo.width, photo.height, photo.stride, photo.channels,
                                               &options.raw, &out, report));
        return camera(out);
    }

    const bc_estimator* raw() const noexcept { return e_; }

private:
    bc_estimator* e_ = nullptr;
};
#endif

}  // namespace bc

#endif  // BROWN_CONRADY_HPP
