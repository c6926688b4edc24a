//! Scripted runs (`--frames N` and its companions), for tests and benchmarks: frame-time
//! bookkeeping, the model switch and re-bake at a given frame, and the closing statistics.

use super::App;

impl App {
    /// Smooths the frame time for the panel and, in a scripted run, records it (separately while a
    /// bake runs).
    pub(super) fn time_frame(&mut self) {
        let now = std::time::Instant::now();
        if let Some(last) = self.last_frame {
            let ms = (now - last).as_secs_f32() * 1000.0;
            self.frame_ms = if self.frame_ms == 0.0 { ms } else { 0.9 * self.frame_ms + 0.1 * ms };
            if self.mesh.is_some() && self.args.frames.is_some() && self.frames_ready > 0 {
                if self.job.is_some() {
                    self.baking_times.push(ms);
                } else {
                    self.frame_times.push(ms);
                }
            }
        }
        self.last_frame = Some(now);
    }

    /// `--rebake-at K` and `--switch-model-at K:M`, at frame K; `--spin-env` every frame once the
    /// scene is ready (as `--frames` counts them: the last of N frames shows the sky turned N steps).
    pub(super) fn scripted_events(&mut self) {
        if let Some(step) = self.args.spin_env.filter(|s| s.is_finite() && self.mesh.is_some()) {
            self.settings.env_rotation = (self.settings.env_rotation + step).rem_euclid(360.0);
        }
        if self.args.rebake_at == Some(self.frames_ready) && self.job.is_none() && self.mesh.is_some() {
            self.args.bake.no_cache = true;
            self.start(self.scene_path.clone(), true);
        }
        if let (Some(n), Some((k, m))) = (self.args.frames, self.args.switch_model_at)
            && self.frames_ready == k
            && k < n
        {
            self.model = m;
        }
    }

    /// Whether a scripted run has drawn its last frame.
    pub(super) fn last_scripted_frame(&self) -> bool {
        self.args.frames.is_some_and(|n| self.frames_ready >= n)
    }

    /// Prints the frame-time statistics of a scripted run (read by the tests and benchmarks).
    pub(super) fn report_frames(&self) {
        let mut t = self.frame_times.clone();
        t.sort_by(f32::total_cmp);
        if t.is_empty() {
            return;
        }
        let mean = t.iter().sum::<f32>() / t.len() as f32;
        let [x, y, w, h] = self.region;
        println!("3D region: {x} {y} {w} {h}");
        println!(
            "frames: {}, model {}, mean frame time {mean:.2} ms ({:.1} FPS), median {:.2} ms, max {:.2} ms",
            t.len(),
            self.model,
            1000.0 / mean,
            t[t.len() / 2],
            t[t.len() - 1]
        );
        if !self.baking_times.is_empty() {
            let b = &self.baking_times;
            let mean = b.iter().sum::<f32>() / b.len() as f32;
            let max = b.iter().copied().fold(0.0f32, f32::max);
            println!("frames while baking: {}, mean frame time {mean:.2} ms, max {max:.2} ms", b.len());
        }
    }
}
