//! A reference render off the caller's thread: one sample per pixel a pass on its own thread pool, the latest
//! pass shared with the caller, stopped at the next pass boundary by [`BackgroundRender::cancel`] (or on drop).
//! The app's Reference view runs the path tracer this way so that the frame never waits for it.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use super::{Integrator, ReferenceScene, Rendered, render_while};

/// Stack of the render's threads, bytes.
const STACK_BYTES: usize = 16 << 20;

/// Runs `work` on a new thread inside its own rayon pool of `threads` threads (at least 1), so that its parallel
/// loops use those and not the caller's; every thread gets [`STACK_BYTES`] of stack (the BVH build and the
/// tracer recurse). Returns whether the thread started.
pub fn spawn_pooled(threads: usize, work: impl FnOnce() + Send + 'static) -> bool {
    std::thread::Builder::new()
        .stack_size(STACK_BYTES)
        .spawn(move || {
            match rayon::ThreadPoolBuilder::new()
                .num_threads(threads.max(1))
                .stack_size(STACK_BYTES)
                .build()
            {
                Ok(pool) => pool.install(work),
                Err(_) => work(),
            }
        })
        .is_ok()
}

/// A progressive render running in the background.
pub struct BackgroundRender {
    cancel: Arc<AtomicBool>,
    latest: Arc<Mutex<Option<Rendered>>>,
    done: Arc<AtomicBool>,
    started: bool,
}

impl BackgroundRender {
    /// Starts rendering the scene `scene` makes (on the render's thread: a BVH build does not hold up the caller)
    /// with `method`, up to `spp` samples per pixel (one a pass, seed `seed`), on a pool of `threads` threads (at
    /// least 1), so the caller's own threads keep running.
    pub fn start<I: Integrator + Send + 'static>(
        scene: impl FnOnce() -> ReferenceScene + Send + 'static,
        method: I,
        spp: u32,
        seed: u64,
        threads: usize,
    ) -> Self {
        let (cancel, latest, done) = (
            Arc::new(AtomicBool::new(false)),
            Arc::new(Mutex::new(None)),
            Arc::new(AtomicBool::new(false)),
        );
        let job = (cancel.clone(), latest.clone(), done.clone());
        let spawned = spawn_pooled(threads, move || {
            let (cancel, latest, done) = job;
            let scene = scene();
            render_while(&scene, &method, spp.max(1), seed, spp.max(1), |r| {
                if let Ok(mut slot) = latest.lock() {
                    *slot = Some(r.clone());
                }
                !cancel.load(Ordering::Relaxed)
            });
            done.store(true, Ordering::Relaxed);
        });
        if !spawned {
            done.store(true, Ordering::Relaxed);
        }
        Self {
            cancel,
            latest,
            done,
            started: spawned,
        }
    }

    /// The latest finished pass, taken (so each pass is returned once); `None` while no new pass has finished.
    pub fn take_pass(&self) -> Option<Rendered> {
        self.latest.lock().ok()?.take()
    }

    /// Asks the render to stop after its current pass; returns at once.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// Whether the render thread started (the OS may refuse a thread).
    pub fn started(&self) -> bool {
        self.started
    }

    /// Whether the render thread has finished (all its samples, or cancelled).
    pub fn finished(&self) -> bool {
        self.done.load(Ordering::Relaxed)
    }
}

impl Drop for BackgroundRender {
    fn drop(&mut self) {
        self.cancel();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::tracer::PathTracer;
    use crate::scene::Scene;
    use std::path::Path;
    use std::time::{Duration, Instant};

    fn scene() -> ReferenceScene {
        let ron = "(groom: Procedural((seed: 1, style: Straight, strands: 40, points_per_strand: 4, length: 0.1,
              radius: 2e-4, scalp: (center: (0, 0, 0), radius: 0.02, axis: (0, 1, 0), cap_angle_deg: 80))),
            fiber: Inline((model: Chiang((beta_m: 0.3, beta_n: 0.3, alpha_deg: 2.0)), absorption: SigmaA((0.2, 0.3, 0.5)))),
            camera: (position: (0, -0.03, -0.3), target: (0, -0.03, 0), fov_y_deg: 35, resolution: (12, 12)),
            lights: [Directional(direction: (0, 0, 1), irradiance: (1, 1, 1))])";
        let path = Path::new("t.scene.ron");
        let scene = Scene::from_ron(ron.as_bytes(), path).unwrap();
        ReferenceScene::new(&scene, &scene.strands(path).unwrap(), scene.fiber_params(path).unwrap())
    }

    fn wait_until(what: &str, done: impl Fn() -> bool) {
        let start = Instant::now();
        while !done() {
            assert!(
                start.elapsed() < Duration::from_secs(30),
                "timed out waiting for {what}"
            );
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Passes arrive one sample at a time and reach the foreground render's image exactly (same streams).
    #[test]
    fn passes_arrive_and_match_the_foreground_render() {
        let s = scene();
        let tracer = PathTracer::new(&s.fiber);
        let job = BackgroundRender::start(
            {
                let s = s.clone();
                move || s
            },
            tracer.clone(),
            4,
            7,
            1,
        );
        wait_until("the job", || job.finished());
        let last = job.take_pass().expect("a pass");
        assert_eq!(last.spp, 4);
        assert!(job.take_pass().is_none(), "each pass is taken once");
        let direct = crate::reference::render(&s, &tracer, 4, 7, 2, |_| {});
        assert_eq!(last.image.pixels, direct.image.pixels);
    }

    /// A cancelled render stops at the next pass boundary, far short of its samples.
    #[test]
    fn cancel_stops_at_the_next_pass() {
        let s = scene();
        let tracer = PathTracer::new(&s.fiber);
        let job = BackgroundRender::start(move || s, tracer, 1_000_000, 1, 1);
        wait_until("a first pass", || job.latest.lock().unwrap().is_some());
        job.cancel();
        wait_until("the cancelled job", || job.finished());
        let spp = job.take_pass().map_or(0, |r| r.spp);
        assert!(spp < 1_000_000, "it rendered every sample: {spp}");
    }
}
