//! The C and C++ programs of the repository, compiled with the system compilers against
//! the library this test build produced, and run: plain, under AddressSanitizer and
//! UndefinedBehaviorSanitizer, and under valgrind.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The repository root.
fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("repo root")
        .to_path_buf()
}

/// The profile directory holding this test and the library (`target/release`, say).
fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable");
    exe.parent()
        .and_then(Path::parent)
        .expect("target/<profile>")
        .to_path_buf()
}

/// A scratch directory for one test's binaries.
fn scratch(name: &str) -> PathBuf {
    let dir = profile_dir().join("c-programs").join(name);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// The directory with the C libraries (`.a` and `.so`) built from this source tree.
///
/// The test binary links the crate's rlib, and cargo builds the library's other crate types
/// (`staticlib`, `cdylib`) in the same rustc run, into the same `deps` directory: the C
/// programs link exactly the code these tests were built from, with no second build.
fn library_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let deps = profile_dir().join("deps");
        for name in ["libbrown_conrady_ffi.a", "libbrown_conrady_ffi.so"] {
            assert!(
                deps.join(name).exists(),
                "{} is missing: cargo builds it with the rlib",
                deps.join(name).display()
            );
        }
        deps
    })
}

/// Runs `command`, fails the test with its stderr unless it succeeds, and returns its output.
fn succeeds(command: &mut Command) -> std::process::Output {
    let out = command.output().expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn static_library() -> PathBuf {
    let lib = library_dir().join("libbrown_conrady_ffi.a");
    assert!(lib.exists(), "{} is missing after the build", lib.display());
    lib
}

/// Compiles `source` into `out`, failing the test with the compiler's output.
fn compile(compiler: &str, source: &str, flags: &[&str], out: &Path) {
    compile_with_libraries(compiler, source, flags, &[], out);
}

/// [`compile`], linking `libraries` after the library under test.
fn compile_with_libraries(
    compiler: &str,
    source: &str,
    flags: &[&str],
    libraries: &[&str],
    out: &Path,
) {
    let feature: &[&str] = if cfg!(feature = "onnx") {
        &["-DBC_FEATURE_ONNX"]
    } else {
        &[]
    };
    let status = Command::new(compiler)
        .args(flags)
        .args(feature)
        .arg("-I")
        .arg(repo().join("include"))
        .arg(repo().join(source))
        .arg(static_library())
        .args(libraries)
        .args(["-lpthread", "-ldl", "-lm", "-o"])
        .arg(out)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {compiler}: {e}"));
    assert!(
        status.status.success(),
        "{compiler} {source} failed:\n{}",
        String::from_utf8_lossy(&status.stderr)
    );
}

/// Runs a program (optionally under a wrapper such as valgrind) and returns its stdout.
fn run(wrapper: &[&str], exe: &Path) -> String {
    let mut command = match wrapper.split_first() {
        Some((tool, args)) => {
            let mut c = Command::new(tool);
            c.args(args).arg(exe);
            c
        }
        None => Command::new(exe),
    };
    let tiny_model = repo().join("tests/data/models/tiny.onnx");
    let out = command
        .env("BC_TINY_MODEL", tiny_model)
        .env(
            "BC_SIGMA_MODEL",
            repo().join("tests/data/models/tiny-sigma.onnx"),
        )
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", exe.display()));
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{} failed ({}):\n{stdout}\n{}",
        exe.display(),
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

const C_FLAGS: &[&str] = &[
    "-std=c11",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-g",
    "-D_DEFAULT_SOURCE",
];
const CXX_FLAGS: &[&str] = &[
    "-std=c++17",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-pedantic",
    "-g",
];
const SANITIZERS: &[&str] = &[
    "-fsanitize=address,undefined",
    "-fno-sanitize-recover=all",
    "-fno-omit-frame-pointer",
];

fn with(base: &[&'static str], extra: &[&'static str]) -> Vec<&'static str> {
    base.iter().chain(extra).copied().collect()
}

#[test]
fn c_abi_checks_pass_under_address_and_undefined_sanitizers() {
    let exe = scratch("asan").join("abi_checks");
    compile(
        "cc",
        "ffi/tests/c/abi_checks.c",
        &with(C_FLAGS, SANITIZERS),
        &exe,
    );
    let out = run(&[], &exe);
    assert!(out.contains(" passed, 0 failed"), "{out}");
}

#[test]
fn c_abi_checks_pass_under_valgrind() {
    if Command::new("valgrind").arg("--version").output().is_err() {
        assert!(
            std::env::var_os("CI").is_none(),
            "valgrind is required in CI"
        );
        eprintln!("valgrind not installed: skipped");
        return;
    }
    let exe = scratch("valgrind").join("abi_checks");
    compile("cc", "ffi/tests/c/abi_checks.c", C_FLAGS, &exe);
    let out = run(
        &[
            "valgrind",
            "--quiet",
            "--error-exitcode=99",
            "--leak-check=full",
            "--errors-for-leak-kinds=definite",
        ],
        &exe,
    );
    assert!(out.contains(" passed, 0 failed"), "{out}");
}

#[test]
fn every_call_gives_one_threads_answer_on_eight_threads_at_once() {
    let exe = scratch("threads").join("threads");
    compile(
        "cc",
        "ffi/tests/c/threads.c",
        &with(C_FLAGS, &["-pthread"]),
        &exe,
    );
    let out = run(&[], &exe);
    assert!(out.contains("8 passed, 0 failed"), "{out}");
}

#[test]
fn cpp_api_checks_pass_under_address_and_undefined_sanitizers() {
    let exe = scratch("cpp-api").join("api");
    compile(
        "c++",
        "ffi/tests/cpp/api.cpp",
        &with(CXX_FLAGS, SANITIZERS),
        &exe,
    );
    let out = run(&[], &exe);
    assert!(out.contains(" passed, 0 failed"), "{out}");
}

/// The flag for where Debian's libopencv-dev puts OpenCV's headers.
const OPENCV_INCLUDE: &str = "-I/usr/include/opencv4";

#[test]
fn the_opencv_adapter_agrees_with_opencv() {
    if !Path::new(&OPENCV_INCLUDE[2..])
        .join("opencv2/calib3d.hpp")
        .exists()
    {
        assert!(
            std::env::var_os("CI").is_none(),
            "OpenCV's headers are required in CI (.ci/run installs them)"
        );
        eprintln!("OpenCV not installed: skipped");
        return;
    }
    let exe = scratch("opencv").join("opencv_adapter");
    compile_with_libraries(
        "c++",
        "ffi/tests/cpp/opencv_adapter.cpp",
        &with(CXX_FLAGS, &[OPENCV_INCLUDE]),
        &["-lopencv_calib3d", "-lopencv_imgproc", "-lopencv_core"],
        &exe,
    );
    let out = run(&[], &exe);
    println!("{out}");
    assert!(out.contains(" passed, 0 failed"), "{out}");
}

#[test]
fn c_quickstart_example_runs() {
    let exe = scratch("c-example").join("quickstart");
    compile(
        "cc",
        "examples/c/quickstart.c",
        &with(C_FLAGS, SANITIZERS),
        &exe,
    );
    let out = run(&[], &exe);
    assert!(
        out.contains("fold radius") && out.contains("round-trip error"),
        "{out}"
    );
}

#[test]
fn cpp_quickstart_example_runs() {
    let exe = scratch("cpp-example").join("quickstart");
    compile(
        "c++",
        "examples/cpp/quickstart.cpp",
        &with(CXX_FLAGS, SANITIZERS),
        &exe,
    );
    let out = run(&[], &exe);
    assert!(out.contains("a point beyond the fold is refused"), "{out}");
    assert!(
        out.contains("through OpenCV's K, D and back: k3 same, p1 same"),
        "{out}"
    );
}

/// Installs the library these tests were built with through `ffi/install.sh` into
/// `prefix` (as given, from `cwd`), staged under `DESTDIR` = `stage` when given.
fn install(cwd: &Path, prefix: &str, stage: Option<&Path>) {
    let mut command = Command::new("bash");
    command
        .arg(repo().join("ffi/install.sh"))
        .arg(prefix)
        .current_dir(cwd)
        .env("BC_LIB_DIR", library_dir())
        .env(
            "BC_FEATURES",
            if cfg!(feature = "onnx") { "onnx" } else { "" },
        )
        .env_remove("DESTDIR");
    if let Some(stage) = stage {
        command.env("DESTDIR", stage);
    }
    succeeds(&mut command);
}

/// Whether `exe` loads the shared library at run time.
fn loads_shared_library(exe: &Path, library_path: &Path) -> bool {
    let out = succeeds(
        Command::new("ldd")
            .arg(exe)
            .env("LD_LIBRARY_PATH", library_path),
    );
    String::from_utf8_lossy(&out.stdout).contains("libbrown_conrady.so.0")
}

/// A C program that fails unless the library and the header it was compiled with have
/// the same version.
const VERSION_CHECK: &str = r#"#include <stdio.h>
#include <string.h>
#include "brown_conrady.h"
#define TEXT(x) #x
#define NUMBER(x) TEXT(x)
int main(void) {
    const char *header = NUMBER(BC_VERSION_MAJOR) "." NUMBER(BC_VERSION_MINOR) "." NUMBER(BC_VERSION_PATCH);
    if (strcmp(bc_version(), header) != 0) {
        fprintf(stderr, "library %s, header %s\n", bc_version(), header);
        return 1;
    }
    printf("%s\n", bc_version());
    return 0;
}
"#;

#[test]
fn the_installed_library_links_through_pkg_config_and_cmake_shared_and_static() {
    let dir = scratch("install");
    let _ = std::fs::remove_dir_all(dir.join("prefix"));
    // A relative prefix, as a user types it: the files say where it really is.
    install(&dir, "prefix", None);
    let prefix = dir.join("prefix");
    let lib = prefix.join("lib");
    let pc = std::fs::read_to_string(lib.join("pkgconfig/brown-conrady.pc")).expect(".pc");
    assert!(
        pc.contains(&format!("prefix={}\n", prefix.display())),
        "{pc}"
    );
    std::fs::write(dir.join("version.c"), VERSION_CHECK).expect("write version.c");
    let quickstart = repo().join("examples/c/quickstart.c");
    if cfg!(feature = "onnx") {
        // The estimator's declarations are visible through the installed flags alone.
        assert!(pc.contains("-DBC_FEATURE_ONNX"), "{pc}");
    }
    for (package, shared) in [("brown-conrady", true), ("brown-conrady-static", false)] {
        let flags = succeeds(
            Command::new("pkg-config")
                .args(["--cflags", "--libs", package])
                .env("PKG_CONFIG_PATH", lib.join("pkgconfig")),
        );
        let flags = String::from_utf8(flags.stdout).expect("UTF-8 flags");
        for source in [quickstart.clone(), dir.join("version.c")] {
            let exe = dir.join(format!(
                "{}-{package}",
                source.file_stem().unwrap().to_string_lossy()
            ));
            succeeds(
                Command::new("cc")
                    .arg(&source)
                    .args(flags.split_whitespace())
                    .args(["-lm", "-o"])
                    .arg(&exe),
            );
            succeeds(Command::new(&exe).env("LD_LIBRARY_PATH", &lib));
            assert_eq!(
                loads_shared_library(&exe, &lib),
                shared,
                "{package}: {exe:?}"
            );
        }
    }
    // The CMake package: both targets, from a consumer project.
    let project = dir.join("cmake-consumer");
    let build = dir.join("cmake-build");
    let _ = std::fs::remove_dir_all(&build);
    std::fs::create_dir_all(&project).expect("project dir");
    std::fs::copy(&quickstart, project.join("quickstart.c")).expect("copy source");
    std::fs::write(
        project.join("CMakeLists.txt"),
        "cmake_minimum_required(VERSION 3.16)\n\
         project(consumer C)\n\
         find_package(brown_conrady 0.1 CONFIG REQUIRED)\n\
         add_executable(shared_app quickstart.c)\n\
         target_link_libraries(shared_app PRIVATE brown_conrady::brown_conrady m)\n\
         add_executable(static_app quickstart.c)\n\
         target_link_libraries(static_app PRIVATE brown_conrady::static m)\n",
    )
    .expect("write CMakeLists.txt");
    succeeds(
        Command::new("cmake")
            .arg("-S")
            .arg(&project)
            .arg("-B")
            .arg(&build)
            .arg(format!("-DCMAKE_PREFIX_PATH={}", prefix.display())),
    );
    succeeds(Command::new("cmake").arg("--build").arg(&build));
    // The shared program finds the library through the run path CMake gave it.
    succeeds(&mut Command::new(build.join("shared_app")));
    succeeds(&mut Command::new(build.join("static_app")));
    assert!(loads_shared_library(&build.join("shared_app"), &lib));
    assert!(!loads_shared_library(&build.join("static_app"), &lib));
    // A newer major version than the installed one is refused.
    std::fs::write(
        project.join("CMakeLists.txt"),
        "cmake_minimum_required(VERSION 3.16)\nproject(consumer C)\n\
         find_package(brown_conrady 1.0 CONFIG REQUIRED)\n",
    )
    .expect("write CMakeLists.txt");
    let _ = std::fs::remove_dir_all(&build);
    let refused = Command::new("cmake")
        .arg("-S")
        .arg(&project)
        .arg("-B")
        .arg(&build)
        .arg(format!("-DCMAKE_PREFIX_PATH={}", prefix.display()))
        .output()
        .expect("cmake runs");
    assert!(!refused.status.success());
}

#[test]
fn install_stages_under_destdir_with_the_final_paths_and_a_versioned_soname() {
    let dir = scratch("install-destdir");
    let stage = dir.join("stage");
    let _ = std::fs::remove_dir_all(&stage);
    install(&dir, "/usr/local", Some(&stage));
    let lib = stage.join("usr/local/lib");
    let version = env!("CARGO_PKG_VERSION");
    let real = lib.join(format!("libbrown_conrady.so.{version}"));
    assert!(real.is_file(), "{real:?}");
    for link in [
        "libbrown_conrady.so.0",
        "libbrown_conrady.so",
        "libbrown_conrady_ffi.so",
    ] {
        let target = std::fs::canonicalize(lib.join(link)).expect(link);
        assert_eq!(target, std::fs::canonicalize(&real).unwrap(), "{link}");
    }
    assert!(lib.join("libbrown_conrady.a").is_file());
    let pc = std::fs::read_to_string(lib.join("pkgconfig/brown-conrady-static.pc")).expect(".pc");
    assert!(pc.contains("prefix=/usr/local\n"), "{pc}");
    let dynamic = succeeds(Command::new("readelf").arg("-d").arg(&real));
    let dynamic = String::from_utf8_lossy(&dynamic.stdout);
    assert!(
        dynamic.contains("Library soname: [libbrown_conrady.so.0]"),
        "{dynamic}"
    );
}

/// A binary PPM of `w × h` RGB pixels with a texture, and its pixel bytes.
fn write_ppm(path: &Path, w: u32, h: u32) -> Vec<u8> {
    let pixels: Vec<u8> = (0..h)
        .flat_map(|v| {
            (0..w).flat_map(move |u| {
                [
                    (u * 7 % 256) as u8,
                    (v * 5 % 256) as u8,
                    ((u + v) % 256) as u8,
                ]
            })
        })
        .collect();
    let mut file = format!("P6\n{w} {h}\n255\n").into_bytes();
    file.extend_from_slice(&pixels);
    std::fs::write(path, file).expect("write PPM");
    pixels
}

#[test]
fn c_example_undistorts_a_ppm_file_like_the_rust_library() {
    let dir = scratch("undistort-ppm");
    let exe = dir.join("undistort_ppm");
    compile(
        "cc",
        "examples/c/undistort_ppm.c",
        &with(C_FLAGS, SANITIZERS),
        &exe,
    );
    let (input, output) = (dir.join("in.ppm"), dir.join("out.ppm"));
    let (w, h) = (160u32, 120u32);
    let pixels = write_ppm(&input, w, h);
    succeeds(
        Command::new(&exe)
            .args([&input, &output])
            .args(["80", "-0.25", "0.06", "0", "0.001", "0"]),
    );
    let written = std::fs::read(&output).expect("output file");
    let header = format!("P6\n{w} {h}\n255\n");
    assert!(
        written.starts_with(header.as_bytes()),
        "header of {}",
        output.display()
    );
    let body = &written[header.len()..];

    // The same steps through the Rust library give the same bytes.
    use brown_conrady::maps::OutputCamera;
    use brown_conrady::{Camera, Distortion, ImageSize};
    let size = ImageSize::new(w, h).unwrap();
    let pinhole = Camera::<f64>::from_hfov(80.0, size, 79.5, 59.5).unwrap();
    let cam = pinhole
        .with_distortion(Distortion {
            k1: -0.25,
            k2: 0.06,
            k3: 0.0,
            p1: 0.001,
            p2: 0.0,
        })
        .unwrap();
    let new = cam.optimal_new_intrinsics(size, 0.0, size).unwrap();
    // The C map is f32 and evaluated in f32: the same camera and view, narrowed.
    let cam32 = cam.to_f32().unwrap();
    let n = size.pixel_count();
    let (mut map_x, mut map_y) = (vec![0f32; n], vec![0f32; n]);
    cam32
        .undistort_map(
            &OutputCamera::new(new.intrinsics).to_f32(),
            size,
            &mut map_x,
            &mut map_y,
        )
        .unwrap();
    let mut expected = vec![0u8; pixels.len()];
    brown_conrady::remap::remap(
        &brown_conrady::remap::ImageRef {
            data: &pixels,
            width: w,
            height: h,
            stride: 3 * w as usize,
            channels: 3,
        },
        &map_x,
        &map_y,
        &mut brown_conrady::remap::ImageMut {
            data: &mut expected,
            width: w,
            height: h,
            stride: 3 * w as usize,
            channels: 3,
        },
        brown_conrady::remap::Interpolation::Bilinear,
        brown_conrady::remap::Border::Constant(0),
    )
    .unwrap();
    assert!(
        body == expected.as_slice(),
        "the C example and the library disagree"
    );
    // Alpha 0: the undistorted image has no black border pixels in its valid region.
    assert!(
        new.valid_roi.width > 150 && new.valid_roi.height > 110,
        "{new:?}"
    );

    // The C++ example writes the same image.
    let cpp = dir.join("undistort_image");
    compile(
        "c++",
        "examples/cpp/undistort_image.cpp",
        &with(CXX_FLAGS, SANITIZERS),
        &cpp,
    );
    let cpp_output = dir.join("out-cpp.ppm");
    succeeds(
        Command::new(&cpp)
            .args([&input, &cpp_output])
            .args(["80", "-0.25", "0.06", "0", "0.001", "0"]),
    );
    assert!(
        std::fs::read(&cpp_output).unwrap() == written,
        "the C++ example differs from the C one"
    );

    // A file that is not a PPM is an error, not a crash.
    std::fs::write(dir.join("bad.ppm"), b"P6\n-3 2\n255\n").unwrap();
    let bad = Command::new(&exe)
        .arg(dir.join("bad.ppm"))
        .arg(&output)
        .output()
        .expect("runs");
    assert_eq!(
        bad.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&bad.stderr)
    );
}

#[cfg(feature = "onnx")]
#[test]
fn c_calibrate_example_prints_the_camera_file_of_a_photo() {
    let dir = scratch("calibrate");
    let exe = dir.join("calibrate");
    compile(
        "cc",
        "examples/c/calibrate.c",
        &with(C_FLAGS, SANITIZERS),
        &exe,
    );
    let input = dir.join("photo.ppm");
    write_ppm(&input, 96, 64);
    let tiny = repo().join("tests/data/models/tiny.onnx");
    let out = succeeds(Command::new(&exe).arg(&input).arg(&tiny));
    let text = String::from_utf8(out.stdout).unwrap();
    for key in [
        "\"width\": 96",
        "\"height\": 64",
        "\"hfov_deg\"",
        "\"fx\"",
        "\"fy\"",
        "\"cx\"",
        "\"cy\"",
        "\"k1\"",
        "\"k2\"",
        "\"k3\"",
        "\"p1\"",
        "\"p2\"",
        "\"refined\"",
        "\"refine_confidence\"",
        "\"line_segments\"",
    ] {
        assert!(text.contains(key), "{key} missing in {text}");
    }
    let corrupt = dir.join("corrupt.onnx");
    std::fs::write(&corrupt, b"not a model").unwrap();
    let bad = Command::new(&exe)
        .arg(&input)
        .arg(&corrupt)
        .output()
        .expect("runs");
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("invalid model"));
}
