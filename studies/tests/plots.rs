//! The figures of a two-axis grid: one error-vs-axis plot per swept numeric axis and a heat map
//! per law, written as PNG files.

mod common;
use common::*;

#[test]
fn a_two_axis_grid_draws_line_plots_and_a_heat_map_per_law() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let text = "\
axes:
  controller: [rodr, pd]
  payload_kg: [0, 2, 4]
  inductance_h: [0.0005, 0.001]
  compensate_delay: [false, true]
  duration_s: 1
";
    let (r, out) = run_study(tmp.path(), "p.yaml", text);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let maps: Vec<String> = [
        "rodr_compensate_delay-false",
        "rodr_compensate_delay-true",
        "pd_compensate_delay-false",
        "pd_compensate_delay-true",
    ]
    .iter()
    .map(|g| format!("map_{g}_payload_kg_inductance_h.png"))
    .collect();
    for f in ["error_vs_payload_kg.png", "error_vs_inductance_h.png"]
        .into_iter()
        .map(String::from)
        .chain(maps)
    {
        let p = out.join(&f);
        let bytes = std::fs::read(&p).unwrap_or_else(|e| panic!("{f}: {e}; stdout {}", r.stdout));
        assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "{f} is not a PNG");
        assert!(
            r.stdout.contains(&format!("plot: {}", p.display())),
            "{}",
            r.stdout
        );
    }
    // The table groups by law and the swept non-numeric axis.
    assert!(
        r.stdout.contains("rodr compensate_delay=true"),
        "{}",
        r.stdout
    );
}
