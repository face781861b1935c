// The C++ API (include/brown_conrady.hpp) as a C++ user meets it: views of caller memory
// with padded rows, maps and meshes into caller buffers, remap of every sample type, domain
// checks, refinement, the RAII estimator, and errors as exceptions. Each result is held to
// the C call it wraps. Run by ffi/tests/c_programs.rs. Prints "N passed, M failed".
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "brown_conrady.hpp"

#include "../c/expect.h"

template <typename F> static bc_status status_of(F&& f) {
    try {
        f();
        return BC_OK;
    } catch (const bc::error& e) {
        return e.status();
    }
}

int main() {
    const std::uint32_t W = 120, H = 80, S = W + 9;  // S: map rows padded to S entries
    bc_camera c{};
    c.fx = c.fy = 110;
    c.cx = 59.5;
    c.cy = 39.5;
    c.k1 = -0.3;
    c.k2 = 0.01;  // folds at a normalized radius of 1.09, beyond the corners (0.66)
    c.p1 = 0.001;
    const bc::camera cam(c);

    // Domain checks.
    EXPECT(cam.image_in_domain(W, H));
    EXPECT(cam.valid_radius() > 1.0 && std::isfinite(cam.valid_radius()));
    EXPECT(cam.is_valid_pixel(59.5, 39.5) && !cam.is_valid_pixel(59.5 + 110 * 5, 39.5));
    EXPECT(std::fabs(cam.hfov(W) - 2 * std::atan(60.0 / 110) * 180 / M_PI) < 1e-9);

    // Maps into the caller's padded buffers equal the C call's packed ones.
    std::vector<float> mx(W * H), my(W * H), px((H - 1) * S + W, -1.f), py((H - 1) * S + W, -1.f);
    EXPECT(bc_undistort_map_f32(&c, nullptr, W, H, mx.data(), my.data(), mx.size()) == BC_OK);
    cam.undistort_map(bc::float_map_view{px.data(), py.data(), W, H, S});
    bool same = true;
    for (std::uint32_t v = 0; v < H; ++v) same &= std::memcmp(&px[v * S], &mx[v * W], W * sizeof(float)) == 0;
    EXPECT(same && px[W] == -1.f);
    std::vector<std::int16_t> xy(2 * W * H);
    std::vector<std::uint16_t> frac(W * H);
    cam.undistort_map(bc::fixed_map_view{xy.data(), frac.data(), W, H, 0});
    EXPECT(std::abs(xy[0] + (frac[0] & 31) / 32.0 - mx[0]) <= 1.0 / 64 + 1e-4);
    std::vector<float> dx(W * H), dy(W * H);
    EXPECT(cam.distort_map(bc::float_map_view{dx.data(), dy.data(), W, H, 0}) == 0);
    const double R[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    std::vector<float> rx(W * H), ry(W * H);
    cam.undistort_map(bc::float_map_view{rx.data(), ry.data(), W, H, 0}, nullptr, R);
    EXPECT(rx == mx && ry == my);

    // Remap through views of padded images, every sample type, to the C call's bytes.
    const std::size_t row_bytes = W * 3 + 13;
    std::vector<std::uint8_t> src(H * row_bytes), got(H * row_bytes), want(H * row_bytes);
    for (std::size_t i = 0; i < src.size(); ++i) src[i] = std::uint8_t((i * 31) ^ (i / 17));
    EXPECT(bc_remap_u8(src.data(), W, H, row_bytes, 3, mx.data(), my.data(), want.data(), W, H, row_bytes) == BC_OK);
    const bc::image_view<std::uint8_t> in(src.data(), W, H, 3, row_bytes), out(got.data(), W, H, 3, row_bytes);
    bc::remap(in, bc::const_float_map_view{px.data(), py.data(), W, H, S}, out);
    same = true;
    for (std::uint32_t v = 0; v < H; ++v) same &= std::memcmp(&got[v * row_bytes], &want[v * row_bytes], W * 3) == 0;
    EXPECT(same);
    bc::remap(in, bc::const_float_map_view{mx.data(), my.data(), W, H, 0}, out, bc::remap_options().threads(0));
    same = true;
    for (std::uint32_t v = 0; v < H; ++v) same &= std::memcmp(&got[v * row_bytes], &want[v * row_bytes], W * 3) == 0;
    EXPECT(same);
    bc::remap(in, bc::const_fixed_map_view{xy.data(), frac.data(), W, H, 0}, out,
              bc::remap_options().border_replicate().nearest());
    std::vector<float> fsrc(W * H), fdst(W * H);
    for (std::uint32_t i = 0; i < W * H; ++i) fsrc[i] = 0.5f * (i % W) + 2.0f * (i / W);
    bc::remap(bc::image_view<float>(fsrc.data(), W, H), bc::const_float_map_view{mx.data(), my.data(), W, H, 0},
              bc::image_view<float>(fdst.data(), W, H));
    const std::uint32_t centre = 40 * W + 60;
    EXPECT(std::fabs(fdst[centre] - (0.5f * mx[centre] + 2.0f * my[centre])) < 1e-4);
    std::vector<std::uint16_t> s16(W * H, 1000), d16(W * H);
    bc::remap(bc::image_view<std::uint16_t>(s16.data(), W, H), bc::const_float_map_view{mx.data(), my.data(), W, H, 0},
              bc::image_view<std::uint16_t>(d16.data(), W, H), bc::remap_options().border_constant(70000));
    const float outside_x[1] = {-50.f}, outside_y[1] = {0.f};
    std::uint16_t border16 = 0;
    bc::remap(bc::image_view<std::uint16_t>(s16.data(), W, H), bc::const_float_map_view{outside_x, outside_y, 1, 1, 0},
              bc::image_view<std::uint16_t>(&border16, 1, 1), bc::remap_options().border_constant(70000));
    EXPECT(d16[centre] == 1000 && border16 == 65535);  // the border value saturates to the type

    // A mesh into the caller's table, then remap from it.
    const std::size_t n = bc::camera::mesh_size(W, H, 3, BC_MESH_TI_LDC);
    std::vector<std::int16_t> table(n);
    const double mesh_error = cam.build_mesh(W, H, 3, BC_MESH_TI_LDC, table.data(), table.size());
    EXPECT(mesh_error > 0 && mesh_error < 0.5);
    bc::remap(in, bc::mesh_view{table.data(), table.size(), BC_MESH_TI_LDC, 3}, out);

    // Points into caller buffers, in place.
    double pts[4] = {10, 10, 100, 70};
    const double orig[4] = {10, 10, 100, 70};
    cam.distort(pts, pts, 2);
    cam.undistort(pts, pts, 2);
    EXPECT(std::fabs(pts[0] - orig[0]) < 1e-9 && std::fabs(pts[3] - orig[3]) < 1e-9);

    // Refinement: a photo without lines leaves the first estimate and says why.
    std::vector<std::uint8_t> flat(W * H, 128);
    bc_refine_report report{};
    const bc::camera refined = cam.refined(bc::image_view<const std::uint8_t>(flat.data(), W, H), bc::refine_options(), &report);
    EXPECT(report.outcome == BC_REFINE_TOO_FEW_LINES && refined.raw().k1 == c.k1);

    // Errors are exceptions with the status.
    EXPECT(status_of([&] { cam.undistort_map(bc::float_map_view{px.data(), py.data(), W, H, W - 1}); }) == BC_INVALID_ARGUMENT);
    EXPECT(status_of([&] { bc::remap(in, bc::const_float_map_view{nullptr, py.data(), W, H, 0}, out); }) == BC_NULL_POINTER);
    EXPECT(status_of([&] { bc::remap(in, bc::const_float_map_view{mx.data(), my.data(), W, H, 0}, out,
                                     bc::remap_options().border_constant(NAN)); }) == BC_INVALID_ARGUMENT);

#if defined(BC_FEATURE_ONNX)
    // The estimator: RAII, movable, usable through a const reference.
    const char* tiny = std::getenv("BC_TINY_MODEL");
    if (tiny) {
        bc::estimator first(tiny);
        bc::estimator moved(std::move(first));
        EXPECT(first.raw() == nullptr && moved.raw() != nullptr);
        const bc::image_view<const std::uint8_t> photo(src.data(), W, H, 3, row_bytes);
        bc_camera direct{};
        EXPECT(bc_estimator_estimate_u8(moved.raw(), src.data(), W, H, row_bytes, 3, &direct) == BC_OK);
        EXPECT(std::memcmp(&moved.estimate(photo).raw(), &direct, sizeof direct) == 0);
        EXPECT(!moved.has_uncertainty() && std::isnan(moved.estimate_with_sigma(photo).second[0]));
        EXPECT(!moved.has_lens_head() && std::isnan(moved.estimate_with_error(photo).second));
        bc_refine_report r{};
        moved.estimate_refined(photo, bc::refine_options(), &r);
        EXPECT(std::memcmp(&r.first_estimate, &direct, sizeof direct) == 0);
        EXPECT(status_of([] { bc::estimator missing("/nonexistent.onnx"); }) == BC_INVALID_ARGUMENT);
    }
#endif
    std::printf("%d passed, %d failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
