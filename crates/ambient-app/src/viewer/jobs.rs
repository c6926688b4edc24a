//! Background jobs: loading and baking a scene on a worker thread in the background scheduling
//! class, with progress, cancellation, and a typed outcome the window picks up.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, mpsc};
use std::time::{Duration, Instant};

use ambient_bake::bake::BakeError;
use ambient_bake::{Bake, BakeRequest};
use ambient_scene::Scene;
use winit::event_loop::EventLoopProxy;

use crate::pipeline;

/// How a job ended.
pub(super) enum Outcome {
    /// The scene is loaded and baked.
    Loaded(Box<Loaded>),
    /// Cancelled before it finished (a newer job replaced it, or the user pressed Cancel).
    Cancelled,
    /// It failed; the message names the file and the problem.
    Failed(String),
}

/// A load-and-bake job on the worker thread.
pub(super) struct Job {
    pub(super) done: Arc<AtomicUsize>,
    pub(super) total: Arc<AtomicUsize>,
    pub(super) cancel: Arc<AtomicBool>,
    pub(super) result: mpsc::Receiver<Outcome>,
    pub(super) what: String,
}

/// A loaded and baked scene.
pub(super) struct Loaded {
    pub(super) scene: Scene,
    pub(super) bake: Bake,
    pub(super) path: Option<PathBuf>,
    /// The levels of detail, built in the worker (always: the panel switches them on and off).
    pub(super) lod: ambient_core::lod::LodMesh,
}

/// Wakes the event loop from the worker.
#[derive(Debug)]
pub(super) struct Wake;

pub(super) fn start_job(
    path: Option<PathBuf>,
    request: BakeRequest,
    options: ambient_scene::LoadOptions,
    proxy: EventLoopProxy<Wake>,
) -> Job {
    let done = Arc::new(AtomicUsize::new(0));
    let total = Arc::new(AtomicUsize::new(0));
    let cancel = Arc::new(AtomicBool::new(false));
    let (tx, rx) = mpsc::channel();
    let what = path.as_ref().map_or_else(|| "the default scene".to_owned(), |p| p.display().to_string());
    let (d, t, c) = (done.clone(), total.clone(), cancel.clone());
    std::thread::spawn(move || {
        background_priority();
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get().saturating_sub(1).max(1));
        let work = || -> anyhow::Result<Loaded> {
            let scene = pipeline::load_scene(path.as_deref(), &request.settings, options)?;
            t.store(scene.vertex_count(), Ordering::Relaxed);
            let last_wake = std::sync::Mutex::new(Instant::now());
            let progress = |done: usize, _total: usize| {
                d.store(done, Ordering::Relaxed);
                if let Ok(mut w) = last_wake.lock()
                    && w.elapsed() > Duration::from_millis(50)
                {
                    *w = Instant::now();
                    let _ = proxy.send_event(Wake);
                }
                !c.load(Ordering::Relaxed)
            };
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .start_handler(|_| background_priority())
                .build()?;
            let done = pool.install(|| ambient_bake::bake_scene(scene, &request, &progress))?;
            let (scene, bake) = (done.scene, done.bake);
            let lod = pool.install(|| pipeline::build_lod(&scene, &bake));
            Ok(Loaded { scene, bake, path, lod })
        };
        let outcome = match work() {
            Ok(loaded) => Outcome::Loaded(Box::new(loaded)),
            Err(e) if e.chain().any(|c| matches!(c.downcast_ref::<BakeError>(), Some(BakeError::Cancelled))) => {
                Outcome::Cancelled
            }
            Err(e) => Outcome::Failed(format!("{e:#}")),
        };
        let _ = tx.send(outcome);
        let _ = proxy.send_event(Wake);
    });
    Job { done, total, cancel, result: rx, what }
}

/// Moves the calling thread to the background: Linux's `SCHED_IDLE` class, which runs only when no
/// normal thread wants the CPU (elsewhere: the lowest priority). The loading and baking threads use
/// it, so that the window's thread and the software rasteriser's threads are never made to wait for
/// the bake: a frame while a bake runs costs what it costs without one, and the bake takes the CPU
/// time the frames leave. Lowering one's own priority needs no privileges; a refusal is logged.
/// `AMBIENT_BAKE_NORMAL_PRIORITY=1` keeps the normal priority (the benchmark's baseline).
pub(super) fn background_priority() {
    if std::env::var_os("AMBIENT_BAKE_NORMAL_PRIORITY").is_some_and(|v| v == "1") {
        return;
    }
    #[cfg(target_os = "linux")]
    let result = {
        use thread_priority::unix::{
            NormalThreadSchedulePolicy, ThreadSchedulePolicy, set_thread_priority_and_policy, thread_native_id,
        };
        set_thread_priority_and_policy(
            thread_native_id(),
            thread_priority::ThreadPriority::Min,
            ThreadSchedulePolicy::Normal(NormalThreadSchedulePolicy::Idle),
        )
    };
    #[cfg(not(target_os = "linux"))]
    let result = thread_priority::set_current_thread_priority(thread_priority::ThreadPriority::Min);
    if let Err(e) = result {
        log::warn!("could not lower the bake thread's priority: {e:?}");
    }
}
