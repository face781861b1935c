//! Prints the C header that cbindgen makes of the C ABI crate (`ffi/`, configured by
//! `ffi/cbindgen.toml`), with its comments turned from rustdoc into Doxygen that reads as
//! C (see [`as_c_comments`]). `ffi/tests/header.rs` runs it and compares the output with
//! the committed `include/brown_conrady.h`.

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
    let header = match String::from_utf8(header) {
        Ok(text) => as_c_comments(&text),
        Err(e) => {
            eprintln!("cbindgen wrote a header that is not UTF-8: {e}");
            return ExitCode::FAILURE;
        }
    };
    if let Err(e) = std::io::stdout().write_all(header.as_bytes()) {
        eprintln!("writing the header: {e}");
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}

/// What every function's comment says about threads unless it has its own
/// `# Thread safety` section.
const REENTRANT: &str = "Reentrant: may run on several threads at once (see Thread safety above).";

/// The header with rustdoc's syntax in its `/** */` comments replaced by Doxygen's:
/// intra-doc links ``[`bc_x`]`` become `bc_x()` for functions (which Doxygen links) and
/// `bc_x` otherwise; a `# Safety` section becomes `@pre` (what the caller guarantees);
/// other `# Heading`s become `@par Heading`; and each function's comment ends with its
/// thread safety, the default [`REENTRANT`] where it says none.
fn as_c_comments(header: &str) -> String {
    let functions = declared_functions(header);
    let lines: Vec<&str> = header.lines().collect();
    let mut out = Vec::with_capacity(lines.len() + 64);
    let mut comment: Vec<String> = Vec::new();
    let mut in_comment = false;
    for (i, line) in lines.iter().enumerate() {
        let trimmed = line.trim_start();
        if !in_comment && trimmed == "/**" && !out.is_empty() {
            in_comment = true;
            comment.clear();
            comment.push((*line).to_owned());
            continue;
        }
        if !in_comment {
            out.push((*line).to_owned());
            continue;
        }
        if trimmed != "*/" {
            comment.push(doc_line(line, &functions));
            continue;
        }
        in_comment = false;
        let indent = &line[..line.len() - trimmed.len()];
        let next = lines.get(i + 1).copied().unwrap_or("");
        let documents_function = functions.iter().any(|f| declares(next, f));
        let has_thread_section = comment.iter().any(|l| l.ends_with("@par Thread safety"));
        if documents_function && !has_thread_section {
            comment.push(format!("{indent}*"));
            comment.push(format!("{indent}* @par Thread safety"));
            comment.push(format!("{indent}* {REENTRANT}"));
        }
        out.append(&mut comment);
        out.push((*line).to_owned());
    }
    let mut text = out.join("\n");
    text.push('\n');
    text
}

/// One comment line with links and headings rewritten.
fn doc_line(line: &str, functions: &[String]) -> String {
    let Some(star) = line.find(" * ").map(|i| i + 3) else {
        return line.to_owned();
    };
    let (prefix, text) = line.split_at(star);
    if let Some(heading) = text.strip_prefix("# ") {
        return match heading {
            "Safety" => format!("{prefix}@pre"),
            other => format!("{prefix}@par {other}"),
        };
    }
    let mut rewritten = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(open) = rest.find("[`") {
        let Some(close) = rest[open..].find("`]").map(|c| open + c) else {
            break;
        };
        let name = &rest[open + 2..close];
        rewritten.push_str(&rest[..open]);
        rewritten.push_str(name);
        if functions.iter().any(|f| f == name) {
            rewritten.push_str("()");
        }
        rest = &rest[close + 2..];
    }
    rewritten.push_str(rest);
    format!("{prefix}{rewritten}")
}

/// The names of the functions the header declares (`... bc_name(...);` at line start).
fn declared_functions(header: &str) -> Vec<String> {
    header
        .lines()
        .filter(|l| !l.starts_with(' ') && !l.starts_with('#') && l.ends_with(");"))
        .filter_map(|l| {
            let name_end = l.find('(')?;
            let name_start = l[..name_end].rfind([' ', '*']).map_or(0, |i| i + 1);
            Some(l[name_start..name_end].to_owned())
        })
        .collect()
}

/// Whether `line` is the declaration of `function`.
fn declares(line: &str, function: &str) -> bool {
    !line.starts_with(' ')
        && line
            .find('(')
            .is_some_and(|open| line[..open].ends_with(function) && line.ends_with(");"))
}
