//! The shared library's SONAME on Linux: `libbrown_conrady.so.<major>`, the name
//! `ffi/install.sh` installs it under, so that programs linked against it keep finding a
//! compatible library after minor upgrades.

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    let os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    let major = std::env::var("CARGO_PKG_VERSION_MAJOR").unwrap_or_else(|_| "0".into());
    if os == "linux" {
        println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,libbrown_conrady.so.{major}");
    }
}
