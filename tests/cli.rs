//! The command line's conventions: the program's own description in `--help`, value lists that
//! name their possible values, status lines on standard error (data alone on standard output), and
//! `-q` silencing them.

use std::process::Command;

fn ambient(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ambient")).args(args).output().expect("run ambient")
}

#[test]
fn help_describes_the_program() {
    let out = ambient(&["--help"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("unblocked directions"), "{text}");
    assert!(!text.contains("command-line program"), "the Cargo description leaked into --help: {text}");
    for flag in ["--quiet", "--verbose"] {
        assert!(text.contains(flag), "no {flag} in {text}");
    }
}

/// An unknown model or mapping is refused by the parser, with the list of what is accepted.
#[test]
fn value_lists_name_their_values() {
    let out = ambient(&["render", "--model", "glossy", "--out", "x.png"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("invalid value 'glossy'") && err.contains("phong-cone") && err.contains("n-dot-v"), "{err}");
    let out = ambient(&["lut", "--theta-mapping", "steep", "--out", "x"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("grazing") && err.contains("one-minus-cos"), "{err}");
    let help = String::from_utf8_lossy(&ambient(&["compare", "--help"]).stdout).into_owned();
    assert!(help.contains("possible values") && help.contains("lambert-cone"), "{help}");
}

/// `lut` writes five files (EXR, f32, JSON, KTX2, DDS): the "wrote" lines go to standard error, none to standard output, and
/// `-q` removes them while the files are still written.
#[test]
fn status_lines_go_to_stderr_and_quiet_silences_them() {
    let dir = tempfile::tempdir().expect("tempdir");
    let loud = dir.path().join("loud");
    let out = ambient(&["lut", "--width", "8", "--height", "8", "--out", loud.to_str().expect("utf-8")]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(!stdout.contains("wrote"), "status on stdout: {stdout}");
    assert_eq!(stderr.matches("wrote").count(), 5, "{stderr}");
    let quiet = dir.path().join("quiet");
    let out = ambient(&["-q", "lut", "--width", "8", "--height", "8", "--out", quiet.to_str().expect("utf-8")]);
    assert!(out.status.success());
    assert!(!String::from_utf8_lossy(&out.stderr).contains("wrote"));
    for f in ["eta_lut.exr", "eta_lut.f32", "eta_lut.json"] {
        assert!(quiet.join(f).is_file(), "{f} not written under -q");
    }
}
