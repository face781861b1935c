//! The camera file and label format of the tools (feature `std`): one flat JSON object with
//! the image size, the intrinsics and the five coefficients,
//!
//! ```json
//! {"width": 1280, "height": 720, "hfov_deg": 90.0, "fx": 640.0, "fy": 640.0,
//!  "cx": 639.5, "cy": 359.5, "k1": -0.1, "k2": 0.01, "k3": 0.0, "p1": 0.0, "p2": 0.0}
//! ```
//!
//! which `generate` writes as its label lines (with `index`, `file` and `split` beside),
//! `calibrate` as its answer, `refine_starts --dump` beside each image, and `evaluate`,
//! `error_map` and `training/labels.py` read (`tests/records.rs` holds the two readers to
//! one format). Other keys are ignored; `hfov_deg` is written for people and recomputed
//! from `fx`. A small reader of its own (the format is flat), whose errors name the key.

use json::Parser;

use crate::{Camera, Distortion, Error, ImageSize, Intrinsics};

/// A camera and the size of the image it takes, as camera files and label lines hold them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraRecord {
    /// The camera.
    pub camera: Camera<f64>,
    /// Its image size.
    pub size: ImageSize,
}

/// The camera's keys, in the order a record writes them (after `width`, `height` and
/// `hfov_deg`).
const CAMERA_KEYS: [&str; 9] = ["fx", "fy", "cx", "cy", "k1", "k2", "k3", "p1", "p2"];

impl CameraRecord {
    /// A record of `camera` and `size`.
    #[must_use]
    pub fn new(camera: Camera<f64>, size: ImageSize) -> Self {
        CameraRecord { camera, size }
    }

    /// Reads a record from a JSON object (a camera file, or one label line). The size and
    /// the intrinsics are required; a coefficient that is absent is 0.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] naming the key that is missing (a size or intrinsic), not
    /// a number, or (for `width` and `height`) not a positive integer; naming `json` for
    /// text that is not one JSON object; and the camera's own errors for values it refuses (a focal length not
    /// above zero, say).
    pub fn from_json(text: &str) -> Result<Self, Error> {
        let fields = Parser::new(text).object_numbers()?;
        // The value of `key`, or `default` where it is absent (an error where there is none).
        let number =
            |key: &'static str, default: Option<f64>| match fields.iter().find(|(k, _)| k == key) {
                Some(&(_, Some(v))) => Ok(v),
                Some(&(_, None)) => Err(Error::invalid(key, "is not a number")),
                None => default.ok_or(Error::invalid(key, "is missing")),
            };
        let side = |key: &'static str| {
            let v = number(key, None)?;
            if v.fract() == 0.0 && v >= 1.0 && v <= f64::from(u32::MAX) {
                Ok(v as u32)
            } else {
                Err(Error::invalid(key, "must be a positive integer"))
            }
        };
        let size = ImageSize::new(side("width")?, side("height")?)?;
        // A coefficient that is absent is 0: a camera file for a one-coefficient lens may
        // leave out the others.
        let camera = Camera::new(
            Intrinsics {
                fx: number("fx", None)?,
                fy: number("fy", None)?,
                cx: number("cx", None)?,
                cy: number("cy", None)?,
            },
            Distortion {
                k1: number("k1", Some(0.0))?,
                k2: number("k2", Some(0.0))?,
                k3: number("k3", Some(0.0))?,
                p1: number("p1", Some(0.0))?,
                p2: number("p2", Some(0.0))?,
            },
        )?;
        Ok(CameraRecord { camera, size })
    }

    /// The record as one JSON object on one line: `width`, `height`, `hfov_deg`, then the
    /// intrinsics and the coefficients, each number written so that it reads back to the
    /// same bits.
    #[must_use]
    pub fn to_json(&self) -> String {
        let k = self.camera.intrinsics();
        let d = self.camera.distortion();
        let values = [k.fx, k.fy, k.cx, k.cy, d.k1, d.k2, d.k3, d.p1, d.p2];
        let mut text = format!(
            "{{\"width\": {}, \"height\": {}, \"hfov_deg\": {:?}",
            self.size.width(),
            self.size.height(),
            self.camera.hfov_deg(self.size.width())
        );
        for (key, value) in CAMERA_KEYS.iter().zip(values) {
            // `{:?}` is Rust's shortest representation that reads back exactly, and always
            // has a digit after the point or an exponent: a JSON number (values are finite).
            text.push_str(&format!(", \"{key}\": {value:?}"));
        }
        text.push('}');
        text
    }
}

/// A reader of just enough JSON for a flat object: its top-level keys with their number
/// values (`None` for a value of another kind, which is skipped whole).
mod json {
    use crate::Error;

    pub(super) struct Parser<'a> {
        text: &'a [u8],
        at: usize,
    }

    /// Nesting deeper than this is refused (the format is flat; this bounds the recursion).
    const MAX_DEPTH: usize = 32;

    fn bad(reason: &'static str) -> Error {
        Error::invalid("json", reason)
    }

    impl<'a> Parser<'a> {
        pub(super) fn new(text: &'a str) -> Self {
            Parser {
                text: text.as_bytes(),
                at: 0,
            }
        }

        /// The object's keys and number values; the text must be one object.
        pub(super) fn object_numbers(mut self) -> Result<Vec<(String, Option<f64>)>, Error> {
            let mut fields = Vec::new();
            self.space();
            self.expect(b'{')?;
            self.space();
            if self.peek() == Some(b'}') {
                self.at += 1;
            } else {
                loop {
                    self.space();
                    let key = self.string()?;
                    self.space();
                    self.expect(b':')?;
                    self.space();
                    let value = if matches!(self.peek(), Some(b'-' | b'0'..=b'9')) {
                        Some(self.number()?)
                    } else {
                        self.skip_value(0)?;
                        None
                    };
                    fields.push((key, value));
                    self.space();
                    match self.next() {
                        Some(b',') => continue,
                        Some(b'}') => break,
                        _ => return Err(bad("expected ',' or '}' in the object")),
                    }
                }
            }
            self.space();
            if self.at != self.text.len() {
                return Err(bad("has text after the object"));
            }
            Ok(fields)
        }

        fn peek(&self) -> Option<u8> {
            self.text.get(self.at).copied()
        }

        fn next(&mut self) -> Option<u8> {
            let c = self.peek()?;
            self.at += 1;
            Some(c)
        }

        fn expect(&mut self, c: u8) -> Result<(), Error> {
            if self.next() == Some(c) {
                Ok(())
            } else {
                Err(bad("is not a JSON object"))
            }
        }

        fn space(&mut self) {
            while matches!(self.peek(), Some(b' ' | b'\t' | b'\n' | b'\r')) {
                self.at += 1;
            }
        }

        /// A string, with its escapes decoded.
        fn string(&mut self) -> Result<String, Error> {
            self.expect(b'"').map_err(|_| bad("expected a string"))?;
            let mut out = Vec::new();
            loop {
                match self.next().ok_or(bad("has an unterminated string"))? {
                    b'"' => break,
                    b'\\' => {
                        let c = self.next().ok_or(bad("has an unterminated string"))?;
                        match c {
                            b'"' | b'\\' | b'/' => out.push(c),
                            b'b' => out.push(8),
                            b'f' => out.push(12),
                            b'n' => out.push(b'\n'),
                            b'r' => out.push(b'\r'),
                            b't' => out.push(b'\t'),
                            b'u' => {
                                // Kept as written: keys of the format are ASCII.
                                out.extend_from_slice(b"\\u");
                                for _ in 0..4 {
                                    let h = self.next().ok_or(bad("has a short \\u escape"))?;
                                    if !h.is_ascii_hexdigit() {
                                        return Err(bad("has a bad \\u escape"));
                                    }
                                    out.push(h);
                                }
                            }
                            _ => return Err(bad("has a bad escape")),
                        }
                    }
                    c if c < 0x20 => return Err(bad("has a control character in a string")),
                    c => out.push(c),
                }
            }
            String::from_utf8(out).map_err(|_| bad("is not UTF-8"))
        }

        /// A number, by JSON's grammar, as `f64`.
        fn number(&mut self) -> Result<f64, Error> {
            let start = self.at;
            if self.peek() == Some(b'-') {
                self.at += 1;
            }
            let digits = |p: &mut Self| {
                let from = p.at;
                while matches!(p.peek(), Some(b'0'..=b'9')) {
                    p.at += 1;
                }
                p.at > from
            };
            if !digits(self) {
                return Err(bad("has a malformed number"));
            }
            if self.peek() == Some(b'.') {
                self.at += 1;
                if !digits(self) {
                    return Err(bad("has a malformed number"));
                }
            }
            if matches!(self.peek(), Some(b'e' | b'E')) {
                self.at += 1;
                if matches!(self.peek(), Some(b'+' | b'-')) {
                    self.at += 1;
                }
                if !digits(self) {
                    return Err(bad("has a malformed number"));
                }
            }
            let token = core::str::from_utf8(&self.text[start..self.at])
                .map_err(|_| bad("has a malformed number"))?;
            let v: f64 = token.parse().map_err(|_| bad("has a malformed number"))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(bad("has a number too large for f64"))
            }
        }

        /// Skips one value of any kind.
        fn skip_value(&mut self, depth: usize) -> Result<(), Error> {
            if depth > MAX_DEPTH {
                return Err(bad("is nested too deeply"));
            }
            match self.peek() {
                Some(b'"') => self.string().map(|_| ()),
                Some(b'-' | b'0'..=b'9') => self.number().map(|_| ()),
                Some(open @ (b'{' | b'[')) => {
                    self.at += 1;
                    let close = if open == b'{' { b'}' } else { b']' };
                    self.space();
                    if self.peek() == Some(close) {
                        self.at += 1;
                        return Ok(());
                    }
                    loop {
                        self.space();
                        if open == b'{' {
                            self.string()?;
                            self.space();
                            self.expect(b':')?;
                            self.space();
                        }
                        self.skip_value(depth + 1)?;
                        self.space();
                        match self.next() {
                            Some(b',') => continue,
                            Some(c) if c == close => return Ok(()),
                            _ => return Err(bad("has an unterminated object or array")),
                        }
                    }
                }
                _ => {
                    for word in [&b"true"[..], b"false", b"null"] {
                        if self.text[self.at..].starts_with(word) {
                            self.at += word.len();
                            return Ok(());
                        }
                    }
                    Err(bad("has a value that is not JSON"))
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record() -> CameraRecord {
        let camera = Camera::new(
            Intrinsics {
                fx: 1_001.123_456_789_012_3,
                fy: 999.5,
                cx: 959.5,
                cy: 539.25,
            },
            Distortion {
                k1: -0.281_234_567_890_123,
                k2: 0.09,
                k3: -1.2e-7,
                p1: 7e-4,
                p2: -0.0,
            },
        )
        .unwrap();
        CameraRecord::new(camera, ImageSize::new(1920, 1080).unwrap())
    }

    #[test]
    fn a_record_reads_back_to_the_same_bits() {
        let r = record();
        let text = r.to_json();
        let back = CameraRecord::from_json(&text).unwrap();
        assert_eq!(back, r);
        let bits = |c: &Camera<f64>| {
            let (k, d) = (c.intrinsics(), c.distortion());
            [k.fx, k.fy, k.cx, k.cy, d.k1, d.k2, d.k3, d.p1, d.p2].map(f64::to_bits)
        };
        assert_eq!(bits(&back.camera), bits(&r.camera));
    }

    #[test]
    fn other_keys_of_any_kind_are_skipped() {
        let text = r#" { "index": 7, "file": "a \"quoted\" \\ name\u00e9.png", "split": "test",
            "network": {"sigma": [1, 2.5e-3, {"x": null}], "ok": true}, "width": 640,
            "height": 480, "fx": 500, "fy": 500.0, "cx": 319.5, "cy": 239.5, "k1": -0.1,
            "k2": 0, "k3": 0, "p1": 0, "p2": 1E-3 } "#;
        let r = CameraRecord::from_json(text).unwrap();
        assert_eq!((r.size.width(), r.size.height()), (640, 480));
        assert_eq!(r.camera.distortion().p2, 1e-3);
    }

    #[test]
    fn absent_coefficients_are_zero() {
        let r = CameraRecord::from_json(
            r#"{"width": 96, "height": 64, "fx": 82, "fy": 82, "cx": 48, "cy": 31, "k1": -0.15}"#,
        )
        .unwrap();
        let d = r.camera.distortion();
        assert_eq!([d.k1, d.k2, d.k3, d.p1, d.p2], [-0.15, 0.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn errors_name_the_key() {
        let good = record().to_json();
        let name = |text: &str| match CameraRecord::from_json(text) {
            Err(Error::InvalidArgument { name, .. }) => name,
            other => panic!("{text}: {other:?}"),
        };
        assert_eq!(name(&good.replace("\"cx\"", "\"c\"")), "cx");
        assert_eq!(name(&good.replace("\"k3\": ", "\"k3\": [], \"x\": ")), "k3");
        assert_eq!(
            name(&good.replace("\"width\": 1920", "\"width\": 1920.5")),
            "width"
        );
        assert_eq!(
            name(&good.replace("\"height\": 1080", "\"height\": 0")),
            "height"
        );
        assert_eq!(
            name(&good.replace("\"fx\": ", "\"fx\": \"x\", \"f\": ")),
            "fx"
        );
        assert_eq!(name(&good.replace("\"fy\": 999.5", "\"fy\": -1.0")), "fy");
        for broken in [
            "",
            "[]",
            "{",
            "{\"fx\": 1,}",
            "{\"fx\" 1}",
            "{\"fx\": 01.}",
            "{} x",
        ] {
            assert_eq!(name(broken), "json", "{broken:?}");
        }
        let deep = format!("{{\"a\": {}1{}}}", "[".repeat(100), "]".repeat(100));
        assert_eq!(name(&deep), "json");
        assert_eq!(name("{\"fx\": 1e999}"), "json");
    }
}
