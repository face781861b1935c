//! Prints the C header that cbindgen makes of the C ABI crate (`ffi/`, configured by
//! `ffi/cbindgen.toml`). `ffi/tests/header.rs` runs it and compares the output with the
//! committed `include/brown_conrady.h`.

use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

fn main() -> ExitCode {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let config = match cbindgen::Config::from_file(crate_dir.join("cbindgen.toml")) {
        Ok(config) => config,
        Err(e) => {
            eprintln!("ffi/cbindgen.toml: {e}");
            return ExitCode::FAILURE;
        }
    };
    let bindings = match cbindgen::Builder::new()
        .with_crate(&crate_dir)
        .with_config(config)
        .generate()
    {
        Ok(bindings) => bindings,
        Err(e) => {
            eprintln!("cbindgen: {e}");
            return ExitCode::FAILURE;
        }
    };
    let mut header = Vec::new();
    bindings.write(&mut header);
    if let Err(e) = std::io::stdout().write_all(&header) {
        eprintln!("writing the header: {e}");
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}
