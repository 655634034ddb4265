//! A node's exit summary: one JSON line on stdout (and in its log) written from a
//! `#[derive(Serialize)]` struct, with the separators Python's `json.dumps` uses (`", "` and
//! `": "`), so the line reads as it always has: `{"node": "rodr_controller", "mode": ...}`.

use serde::Serialize;
use serde_json::ser::Formatter;
use std::io::{self, Write};

/// The formatter: compact JSON with a space after each `,` and `:`.
#[derive(Debug, Default)]
struct Spaced;

impl Formatter for Spaced {
    fn begin_array_value<W: ?Sized + Write>(&mut self, w: &mut W, first: bool) -> io::Result<()> {
        if first {
            Ok(())
        } else {
            w.write_all(b", ")
        }
    }

    fn begin_object_key<W: ?Sized + Write>(&mut self, w: &mut W, first: bool) -> io::Result<()> {
        if first {
            Ok(())
        } else {
            w.write_all(b", ")
        }
    }

    fn begin_object_value<W: ?Sized + Write>(&mut self, w: &mut W) -> io::Result<()> {
        w.write_all(b": ")
    }
}

/// `v` as one JSON line. A value serde cannot write (a non-finite float becomes `null`, so only
/// a failing `Serialize` impl) gives `{}`.
pub fn json_line<T: Serialize>(v: &T) -> String {
    let mut out = Vec::new();
    let mut ser = serde_json::Serializer::with_formatter(&mut out, Spaced);
    if v.serialize(&mut ser).is_err() {
        return "{}".to_owned();
    }
    String::from_utf8(out).unwrap_or_else(|_| "{}".to_owned())
}

/// `x` rounded to `decimals` places (a summary's wall time to the millisecond).
pub fn rounded(x: f64, decimals: i32) -> f64 {
    let scale = 10f64.powi(decimals);
    (x * scale).round() / scale
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[derive(Serialize)]
    struct S {
        node: &'static str,
        samples: u64,
        wall_time_s: f64,
        last: Option<[f64; 2]>,
        nested: Inner,
    }

    #[derive(Serialize)]
    struct Inner {
        p50_us: Option<u64>,
    }

    #[test]
    fn the_line_has_pythons_separators_and_reads_back() {
        let line = json_line(&S {
            node: "n",
            samples: 3,
            wall_time_s: rounded(13.65649, 3),
            last: Some([1.5, -2.0]),
            nested: Inner { p50_us: None },
        });
        assert_eq!(
            line,
            r#"{"node": "n", "samples": 3, "wall_time_s": 13.656, "last": [1.5, -2.0], "nested": {"p50_us": null}}"#
        );
        let v: serde_json::Value = serde_json::from_str(&line).unwrap();
        assert_eq!(v["wall_time_s"], 13.656);
    }
}
