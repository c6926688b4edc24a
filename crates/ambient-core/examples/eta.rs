//! Prints η(θ, n), the specular ambient term of a convex Phong surface, for a real exponent:
//! `cargo run -p ambient-core --example eta [N]` (default 10.5).

fn main() {
    let n: f64 = std::env::args().skip(1).find(|a| !a.starts_with('-')).and_then(|a| a.parse().ok()).unwrap_or(10.5);
    println!("theta_deg  eta({n})  (n+1)*eta");
    for theta in [0.0f64, 30.0, 60.0, 85.0, 90.0] {
        let eta = ambient_core::eta::eta(theta.to_radians(), n);
        println!("{theta:9} {eta:.10} {:.10}", (n + 1.0) * eta);
    }
}
