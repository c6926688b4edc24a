//! What the window benchmarks share: an Xvfb display and the parser of the viewer's `frames:` line.

#![allow(clippy::unwrap_used)] // A benchmark fails loudly.

use std::process::{Child, Command, Stdio};

/// Starts Xvfb on a free display (it reports the number on stdout, `-displayfd 1`): the process
/// (kill it at the end) and the display number.
pub fn start() -> (Child, u32) {
    let mut xvfb = Command::new("Xvfb")
        .args(["-displayfd", "1", "-screen", "0", "1920x1080x24", "-nolisten", "tcp"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("Xvfb (apt-get install xvfb)");
    let mut line = String::new();
    std::io::BufRead::read_line(&mut std::io::BufReader::new(xvfb.stdout.take().unwrap()), &mut line).unwrap();
    (xvfb, line.trim().parse().unwrap())
}

/// The number after `after` in one of the viewer's status lines (`frames: 90, mean frame time 31.2 ms, …`).
pub fn field(line: &str, after: &str) -> f64 {
    let rest = &line[line.find(after).unwrap() + after.len()..];
    rest.split_whitespace().next().unwrap().trim_end_matches([',', ')']).parse().unwrap()
}
