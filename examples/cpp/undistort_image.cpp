// Undistort a photo from C++ with the bc:: wrapper: read a binary PPM (P6) or PGM (P5),
// undistort it with the optimal new camera (alpha 0), write the same format.
//
//   undistort_image IN.ppm OUT.ppm [hfov_deg k1 k2 k3 p1 p2]   (defaults: 90 -0.2 0.05 0 0 0)
//
// Build:
//   bash ffi/install.sh ~/.local && export PKG_CONFIG_PATH=~/.local/lib/pkgconfig
//   c++ -std=c++17 examples/cpp/undistort_image.cpp $(pkg-config --cflags --libs brown-conrady-static) -o undistort_image
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>

#include "brown_conrady.hpp"

static bc::image_u8 read_pnm(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::string magic;
    unsigned w = 0, h = 0, maxval = 0;
    if (!(in >> magic >> w >> h >> maxval) || (magic != "P6" && magic != "P5") || maxval != 255 || w == 0 || h == 0) {
        throw std::runtime_error(path + ": not an 8-bit binary PPM (P6) or PGM (P5) without comments");
    }
    in.get();  // the single whitespace after the header
    bc::image_u8 img{w, h, magic == "P6" ? 3u : 1u, {}};
    img.pixels.resize(std::size_t(w) * h * img.channels);
    if (!in.read(reinterpret_cast<char*>(img.pixels.data()), std::streamsize(img.pixels.size()))) {
        throw std::runtime_error(path + ": truncated image");
    }
    return img;
}

static void write_pnm(const std::string& path, const bc::image_u8& img) {
    std::ofstream out(path, std::ios::binary);
    out << (img.channels == 3 ? "P6" : "P5") << "\n" << img.width << " " << img.height << "\n255\n";
    out.write(reinterpret_cast<const char*>(img.pixels.data()), std::streamsize(img.pixels.size()));
    if (!out) throw std::runtime_error(path + ": cannot write");
}

int main(int argc, char** argv) {
    if (argc != 3 && argc != 9) {
        std::cerr << "usage: " << argv[0] << " IN.ppm OUT.ppm [hfov_deg k1 k2 k3 p1 p2]\n";
        return 2;
    }
    double p[6] = {90.0, -0.2, 0.05, 0.0, 0.0, 0.0};
    for (int i = 0; argc == 9 && i < 6; ++i) p[i] = std::atof(argv[3 + i]);
    try {
        const bc::image_u8 src = read_pnm(argv[1]);
        bc_camera c = bc::camera::from_hfov(p[0], src.width, src.height, (src.width - 1) / 2.0, (src.height - 1) / 2.0).raw();
        c.k1 = p[1], c.k2 = p[2], c.k3 = p[3], c.p1 = p[4], c.p2 = p[5];
        const bc::camera cam(c);
        bc_roi roi{};
        const bc::camera view = cam.optimal_new_camera(src.width, src.height, 0.0, &roi);
        write_pnm(argv[2], bc::remap(src, cam.undistort_map(src.width, src.height, &view)));
        std::printf("undistorted %ux%u: fx %.2f -> %.2f, valid region %ux%u\n", src.width, src.height, c.fx,
                    view.raw().fx, roi.width, roi.height);
        return 0;
    } catch (const std::exception& e) {
        std::cerr << "error: " << e.what() << "\n";
        return 1;
    }
}
