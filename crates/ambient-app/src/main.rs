//! `ambient`: generalised ambient reflection (Zhang & Gao) — bakes, renders, ground truth, tables.

fn main() -> std::process::ExitCode {
    ambient_app::main()
}
