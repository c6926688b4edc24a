//! `ambient eta` and `ambient plot-eta` end to end, against the independent multiple-precision
//! reference `tests/data/eta_reference.csv` (mpmath, from the defining integral).

use std::process::Command;

fn ambient(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ambient")).args(args).output().expect("run ambient")
}

fn reference() -> Vec<(f64, String, f64)> {
    let text = include_str!("data/eta_reference.csv");
    text.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            (v[0].parse().expect("theta"), v[1].to_owned(), v[2].parse().expect("eta"))
        })
        .collect()
}

/// Every reference point: θ every 5°, integer and non-integer n up to 10 000. Tolerance 1e-9
/// relative (the foundation issue's promise); the measured worst is ~5e-15.
#[test]
fn csv_matches_independent_reference() {
    let reference = reference();
    let mut ns: Vec<String> = reference.iter().map(|r| r.1.clone()).collect();
    ns.dedup();
    let out = ambient(&["eta", "--theta", "0:90:5", "--n", &ns.join(","), "--csv"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).expect("utf-8");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("theta_deg,n,eta"), "exact header");
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 19 * ns.len(), "one row per pair");
    let mut worst = 0.0_f64;
    for ((t, n, e), row) in reference.iter().zip(&rows) {
        let f: Vec<&str> = row.split(',').collect();
        assert_eq!(f.len(), 3, "{row}");
        assert_eq!(f[0].parse::<f64>().expect("theta"), *t);
        assert_eq!(f[1].parse::<f64>().expect("n"), n.parse::<f64>().expect("n"));
        // At least 15 significant digits in the mantissa.
        let mantissa = f[2].split(['e', 'E']).next().unwrap_or_default();
        let digits = mantissa.chars().filter(char::is_ascii_digit).collect::<String>();
        assert!(digits.trim_start_matches('0').len() >= 15, "too few digits: {}", f[2]);
        let got: f64 = f[2].parse().expect("eta");
        assert!(got.is_finite());
        let rel = ((got - e) / e).abs();
        worst = worst.max(rel);
        assert!(rel <= 1e-9, "theta={t} n={n}: {got} vs reference {e} (rel {rel:.2e})");
    }
    eprintln!("ambient eta --csv: {} rows, worst relative error {worst:.2e}", rows.len());
}

#[test]
fn bad_input_gives_clear_errors() {
    for (args, needle) in [
        (&["eta", "--theta", "95", "--n", "1"][..], "between 0 and 90"),
        (&["eta", "--theta", "10", "--n", "-1"][..], ">= 0"),
        (&["eta", "--theta", "abc", "--n", "1"][..], "not a number"),
        (&["eta", "--theta", "0:90:0", "--n", "1"][..], "step must be positive"),
        (&["eta", "--theta", "nan", "--n", "1"][..], "not finite"),
    ] {
        let out = ambient(args);
        assert!(!out.status.success(), "{args:?} should fail");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: stderr lacks '{needle}': {err}");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    }
}

#[test]
fn plot_eta_writes_a_png() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("fig1.png");
    let out = ambient(&["plot-eta", "--out", path.to_str().expect("utf-8 path"), "--width", "800", "--height", "300"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let bytes = std::fs::read(&path).expect("fig1.png written");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    // Width and height from the IHDR chunk.
    assert_eq!(u32::from_be_bytes([bytes[16], bytes[17], bytes[18], bytes[19]]), 800);
    assert_eq!(u32::from_be_bytes([bytes[20], bytes[21], bytes[22], bytes[23]]), 300);
    // A folder that cannot be created (its parent is a file): a clear error naming the path.
    let blocker = path.with_file_name("a-file");
    std::fs::write(&blocker, b"x").expect("write");
    let target = blocker.join("fig1.png");
    let bad = ambient(&["plot-eta", "--out", target.to_str().expect("utf-8 path")]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains(target.to_str().expect("utf-8")));
}
