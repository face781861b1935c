// brown-conrady from C++: the quickstart of examples/c with the bc:: wrapper.
//
//   bash ffi/install.sh ~/.local && export PKG_CONFIG_PATH=~/.local/lib/pkgconfig
//   c++ -std=c++17 examples/cpp/quickstart.cpp $(pkg-config --cflags --libs brown-conrady-static) -o quickstart && ./quickstart
#include <cmath>
#include <cstdio>

#include "brown_conrady.hpp"

int main() {
    const std::uint32_t width = 1920, height = 1080;
    const bc::camera cam = bc::camera::from_hfov(90.0, width, height, 959.5, 539.5).sampled(width, height, 40.0, 42);
    const bc_camera& c = cam.raw();
    std::printf("k1=%.6f k2=%.6f k3=%.6f p1=%.6f p2=%.6f, fold radius %g\n", c.k1, c.k2, c.k3, c.p1, c.p2,
                cam.fold_radius());
    const auto k1 = cam.interval(bc::coefficient::k1, width, height, 40.0);
    std::printf("k1 range for 40 px at (0, 0): [%.6g, %.6g]\n", k1[0], k1[1]);

    const std::vector<bc::point> ideal = {{0.0, 0.0}, {959.5, 539.5}, {1919.0, 1079.0}};
    const auto back = cam.undistort(cam.distort(ideal));
    double worst = 0.0;
    for (std::size_t i = 0; i < ideal.size(); ++i) {
        worst = std::fmax(worst, std::hypot(back[i][0] - ideal[i][0], back[i][1] - ideal[i][1]));
    }
    std::printf("round-trip error: %.3g px\n", worst);

    // Between OpenCV's K and D (k1, k2, p1, p2, k3) and a camera, without relying on field order.
    double K[9], D[5];
    cam.to_opencv(K, D);
    const bc::camera same = bc::camera::from_opencv(K, D, 5);
    std::printf("through OpenCV's K, D and back: k3 %s, p1 %s\n", same.raw().k3 == c.k3 ? "same" : "DIFFERENT",
                same.raw().p1 == c.p1 ? "same" : "DIFFERENT");

    try {
        bc_camera zero_focal{};
        zero_focal.fy = 500.0;
        bc::camera refused(zero_focal);
        return 1;
    } catch (const bc::error& e) {
        std::printf("a zero focal length is refused: %s\n", e.what());
    }
    try {
        bc_camera c_barrel{};
        c_barrel.fx = c_barrel.fy = 500.0;
        c_barrel.cx = 320.0;
        c_barrel.cy = 240.0;
        c_barrel.k1 = -0.4;
        const bc::camera barrel(c_barrel);
        barrel.undistort({{5000.0, 240.0}});
        return 1;
    } catch (const bc::error& e) {
        std::printf("a point beyond the fold is refused: %s\n", e.what());
        if (e.status() != BC_OUT_OF_DOMAIN) return 1;
    }
    return worst < 1e-6 ? 0 : 1;
}
