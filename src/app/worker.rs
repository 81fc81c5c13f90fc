//! The app's worker threads. The UI thread only submits requests and drains messages.
//!
//! - The **fast worker** runs the analysis core and the controller (≈ 6 ms at n = 100), then
//!   the simulation of each request, beside the rest of the analysis views (Bode, loci,
//!   friction; a scoped thread), and sends the time responses as soon as the integration
//!   ends, their verdicts still pending.
//! - The **verdict worker** makes the end-state verdicts of the latest simulation (the
//!   full-order loop at the final operating point, ≈ 25 ms at n = 100) and sends them
//!   after the time responses; the next simulation does not wait for them.
//! - The **slow worker** runs the root-locus thresholds, the k_fr sweep and the full-order
//!   checks (tens of milliseconds at n = 100, the sweep cached). It waits for the parameters
//!   to rest for a moment (debounce) and abandons its work when a newer request arrives.
//!
//! Each worker holds one slot, not a queue: a newer request overwrites a pending one, so a
//! worker that finishes always starts on the latest parameters (no stale work piles up). The
//! verdict worker's slot holds the integrated runs of a simulation; newer runs supersede
//! older ones (checked between cases).

use super::compute::{self, AnalysisView, SimView, SlowView, Tol, Verdicts};
use crate::analysis::Sweep;
use crate::scenario::Scenario;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Live relative tolerance, of the fast preview while a slider is dragged
/// ([`super::TolMode::FastPreview`]; the default is accurate runs while dragging). It trades
/// accuracy for speed: fewer steps than at the scenario's 1e-6 / 1e-7, most of all with
/// `sim.method = "rodas4"`, whose φ̇₀ is then off by ≈ 1e-2 rad/s (the modal method's by
/// ≈ 2e-5 rad/s, `tests/modal.rs`); the time is measured by `pfclab bench --gui` (sim_med).
/// The accurate run follows on release.
pub const LIVE_RTOL: f64 = 1e-3;
/// Live absolute tolerance [rad/s].
pub const LIVE_ATOL: f64 = 1e-4;

/// One recompute request.
#[derive(Debug, Clone)]
pub struct Request {
    /// Increasing id; a larger id supersedes a smaller one.
    pub id: u64,
    /// The parameters, with the simulation tolerances to use.
    pub scenario: Scenario,
    /// Which tolerances those are (shown in the UI).
    pub tol: Tol,
    /// When the UI made the request (for the latency shown in the status bar).
    pub submitted: Instant,
}

/// The workers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Worker {
    /// Analysis and simulation of every request.
    Fast,
    /// The end-state verdicts of the latest simulation.
    Verdict,
    /// Root loci, k_fr sweep and full-order checks, debounced.
    Slow,
}

/// What the workers send back.
#[derive(Debug)]
pub enum Msg {
    /// A worker started a stage of request `id`.
    Busy { id: u64, worker: Worker, what: &'static str },
    /// The fast stage.
    Analysis { id: u64, submitted: Instant, result: Result<AnalysisView, String> },
    /// The simulation, its verdicts pending.
    Sim { id: u64, submitted: Instant, result: Result<SimView, String> },
    /// The verdicts of the simulation of request `id`.
    Verdict { id: u64, submitted: Instant, result: Result<Verdicts, String> },
    /// A piece of the slow stage (fields fill in as they finish).
    Slow { id: u64, view: SlowView },
    /// The slow stage failed (not sent when superseded).
    SlowError { id: u64, error: String },
    /// A worker has nothing left to do for request `id`.
    Idle { id: u64, worker: Worker },
}

struct Slot<T> {
    pending: Mutex<Option<T>>,
    cv: Condvar,
    latest: AtomicU64,
}

/// What the slots hold: something with a request id.
trait Job {
    fn id(&self) -> u64;
}

impl Job for Request {
    fn id(&self) -> u64 {
        self.id
    }
}

/// The integrated runs of a simulation, for the verdict worker.
struct VerdictJob {
    id: u64,
    submitted: Instant,
    runs: Vec<crate::sim::Run>,
}

impl Job for VerdictJob {
    fn id(&self) -> u64 {
        self.id
    }
}

impl<T: Job> Slot<T> {
    fn new() -> Arc<Self> {
        Arc::new(Self { pending: Mutex::new(None), cv: Condvar::new(), latest: AtomicU64::new(0) })
    }

    fn put(&self, r: T) {
        self.latest.store(r.id(), Ordering::SeqCst);
        if let Ok(mut p) = self.pending.lock() {
            *p = Some(r);
        }
        self.cv.notify_all();
    }

    /// Blocks until a request is pending (or shutdown); takes it.
    fn take(&self, stop: &AtomicBool) -> Option<T> {
        let mut p = self.pending.lock().ok()?;
        loop {
            if stop.load(Ordering::SeqCst) {
                return None;
            }
            if let Some(r) = p.take() {
                return Some(r);
            }
            p = self.cv.wait_timeout(p, Duration::from_millis(200)).ok()?.0;
        }
    }

    /// Waits `quiet` for a newer request; returns the newest one when the slot stays quiet.
    fn debounce(&self, mut r: T, quiet: Duration, stop: &AtomicBool) -> Option<T> {
        loop {
            let mut p = self.pending.lock().ok()?;
            let t = Instant::now();
            while p.is_none() && t.elapsed() < quiet && !stop.load(Ordering::SeqCst) {
                p = self.cv.wait_timeout(p, quiet.saturating_sub(t.elapsed())).ok()?.0;
            }
            if stop.load(Ordering::SeqCst) {
                return None;
            }
            match p.take() {
                Some(newer) => r = newer,
                None => return Some(r),
            }
        }
    }

    fn is_stale(&self, id: u64) -> bool {
        self.latest.load(Ordering::SeqCst) != id
    }
}

/// Something to call when a message was sent (the UI's repaint request).
pub(crate) type Wake = Arc<dyn Fn() + Send + Sync>;

/// The workers and the channel back to the UI.
pub struct Workers {
    fast: Arc<Slot<Request>>,
    verdict: Arc<Slot<VerdictJob>>,
    slow: Arc<Slot<Request>>,
    stop: Arc<AtomicBool>,
    /// Messages from the workers.
    pub rx: Receiver<Msg>,
    handles: Vec<JoinHandle<()>>,
}

fn panic_text(p: Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

fn send(tx: &Sender<Msg>, wake: &Mutex<Option<Wake>>, m: Msg) {
    // a stage starting or a worker going idle changes only the status line, which the UI
    // redraws every 100 ms while a worker runs: no frame for it (a frame, 2–3 ms of layout and
    // tessellation headless and 35–40 ms in a software-rendered window, would run beside the
    // stage it announces, on the cores the workers share)
    let quiet = matches!(m, Msg::Busy { .. } | Msg::Idle { .. });
    let _ = tx.send(m);
    if quiet {
        return;
    }
    if let Ok(w) = wake.lock() {
        if let Some(w) = w.as_ref() {
            w();
        }
    }
}

impl Workers {
    /// Starts the workers. `wake` is called after each message (set it later with
    /// `Workers::set_wake` if the UI context is not known yet).
    pub fn start() -> (Self, Arc<Mutex<Option<Wake>>>) {
        let (tx, rx) = std::sync::mpsc::channel();
        let fast = Slot::new();
        let verdict = Slot::new();
        let slow = Slot::new();
        let stop = Arc::new(AtomicBool::new(false));
        let wake: Arc<Mutex<Option<Wake>>> = Arc::new(Mutex::new(None));
        let mut handles = Vec::new();
        {
            let (slot, verdict, stop, tx, wake) =
                (fast.clone(), verdict.clone(), stop.clone(), tx.clone(), wake.clone());
            handles.push(
                std::thread::Builder::new()
                    .name("pfclab-fast".into())
                    .spawn(move || fast_loop(&slot, &verdict, &stop, &tx, &wake))
                    .ok(),
            );
        }
        {
            let (slot, stop, tx, wake) = (verdict.clone(), stop.clone(), tx.clone(), wake.clone());
            handles.push(
                std::thread::Builder::new()
                    .name("pfclab-verdict".into())
                    .spawn(move || verdict_loop(&slot, &stop, &tx, &wake))
                    .ok(),
            );
        }
        {
            let (slot, stop, tx, wake) = (slow.clone(), stop.clone(), tx, wake.clone());
            handles.push(
                std::thread::Builder::new()
                    .name("pfclab-slow".into())
                    .spawn(move || slow_loop(&slot, &stop, &tx, &wake))
                    .ok(),
            );
        }
        (Self { fast, verdict, slow, stop, rx, handles: handles.into_iter().flatten().collect() }, wake)
    }

    /// Submits a request to both workers (superseding whatever they had pending).
    pub fn submit(&self, r: Request) {
        self.slow.put(r.clone());
        self.fast.put(r);
    }
}

impl Drop for Workers {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        self.fast.cv.notify_all();
        self.verdict.cv.notify_all();
        self.slow.cv.notify_all();
        for h in self.handles.drain(..) {
            let _ = h.join();
        }
    }
}

fn catch<T>(what: &str, f: impl FnOnce() -> crate::Result<T>) -> crate::Result<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))
        .unwrap_or_else(|p| Err(crate::error::Error::Panic { what: what.to_string(), message: panic_text(p) }))
}

fn fast_loop(
    slot: &Slot<Request>,
    verdicts: &Slot<VerdictJob>,
    stop: &AtomicBool,
    tx: &Sender<Msg>,
    wake: &Mutex<Option<Wake>>,
) {
    while let Some(req) = slot.take(stop) {
        let (id, submitted, sc) = (req.id, req.submitted, &req.scenario);
        send(tx, wake, Msg::Busy { id, worker: Worker::Fast, what: "analysis" });
        let t0 = Instant::now();
        // the core and the controller first: the simulation needs nothing else
        let core = match catch("analysis", || crate::analysis::core(sc)) {
            Ok(c) => c,
            Err(e) => {
                send(tx, wake, Msg::Analysis { id, submitted, result: Err(e.to_string()) });
                if !slot.is_stale(id) {
                    // no simulation follows, so no verdict either
                    send(tx, wake, Msg::Idle { id, worker: Worker::Verdict });
                    send(tx, wake, Msg::Idle { id, worker: Worker::Fast });
                }
                continue;
            }
        };
        let plan = compute::sim_plan(sc, &core);
        // the rest of the analysis view (Bode, loci, friction) beside the simulation
        let rest = || {
            let result =
                catch("analysis", || compute::analysis_view_of(sc, &core, plan.clone(), t0)).map_err(|e| e.to_string());
            send(tx, wake, Msg::Analysis { id, submitted, result });
        };
        let runs = std::thread::scope(|s| {
            let beside = std::thread::Builder::new().name("pfclab-analysis".into()).spawn_scoped(s, rest);
            let runs = simulate(&req, &plan, slot, tx, wake);
            if beside.is_err() {
                rest();
            }
            runs
        });
        // the verdicts go to the verdict worker (the Analysis message is out by now)
        match runs {
            Some(runs) => verdicts.put(VerdictJob { id, submitted, runs }),
            None if !slot.is_stale(id) => send(tx, wake, Msg::Idle { id, worker: Worker::Verdict }),
            None => {}
        }
        if !slot.is_stale(id) {
            send(tx, wake, Msg::Idle { id, worker: Worker::Fast });
        }
    }
}

/// Simulates `req` unless a newer request is waiting, sends the time responses and returns
/// the runs for the verdicts (None if there is no simulation or it was superseded).
fn simulate(
    req: &Request,
    plan: &compute::SimPlan,
    slot: &Slot<Request>,
    tx: &Sender<Msg>,
    wake: &Mutex<Option<Wake>>,
) -> Option<Vec<crate::sim::Run>> {
    let id = req.id;
    // a newer request is waiting: skip this simulation, the newer one is better
    if slot.is_stale(id) {
        return None;
    }
    let what = match req.tol {
        Tol::Live => "simulation (live tolerances)",
        Tol::Accurate => "simulation (accurate tolerances)",
    };
    send(tx, wake, Msg::Busy { id, worker: Worker::Fast, what });
    // a newer request cancels this run (checked every 64 integrator steps)
    let stale = || slot.is_stale(id);
    let (result, runs) = match catch("simulation", || compute::sim_runs(&req.scenario, plan, req.tol, &stale)) {
        Ok((v, runs)) => (Ok(v), Some(runs)),
        Err(crate::error::Error::Cancelled) => return None,
        Err(e) => (Err(e.to_string()), None),
    };
    send(tx, wake, Msg::Sim { id, submitted: req.submitted, result });
    runs
}

fn verdict_loop(slot: &Slot<VerdictJob>, stop: &AtomicBool, tx: &Sender<Msg>, wake: &Mutex<Option<Wake>>) {
    while let Some(job) = slot.take(stop) {
        let id = job.id;
        send(tx, wake, Msg::Busy { id, worker: Worker::Verdict, what: "end-state verdict" });
        // newer runs (or shutdown) supersede these verdicts, checked between cases
        let stale = || slot.is_stale(id) || stop.load(Ordering::SeqCst);
        match catch("verdict", || compute::verdicts(job.runs, &stale)) {
            Err(crate::error::Error::Cancelled) => {}
            r => send(tx, wake, Msg::Verdict { id, submitted: job.submitted, result: r.map_err(|e| e.to_string()) }),
        }
        if !slot.is_stale(id) {
            send(tx, wake, Msg::Idle { id, worker: Worker::Verdict });
        }
    }
}

fn plant_key(sc: &Scenario) -> String {
    format!("{:?}|{:?}|{}", sc.plant, sc.analysis.kfr_sweep, sc.analysis.sweep_points)
}

fn slow_loop(slot: &Slot<Request>, stop: &AtomicBool, tx: &Sender<Msg>, wake: &Mutex<Option<Wake>>) {
    let mut cache: Option<(String, Sweep)> = None;
    while let Some(req) = slot.take(stop) {
        let Some(req) = slot.debounce(req, Duration::from_millis(250), stop) else { return };
        let id = req.id;
        send(tx, wake, Msg::Busy { id, worker: Worker::Slow, what: "root loci and k_fr sweep" });
        let key = plant_key(&req.scenario);
        let cached = cache.as_ref().filter(|c| c.0 == key).map(|c| &c.1);
        let cancelled = || slot.is_stale(id) || stop.load(Ordering::SeqCst);
        let mut new_sweep = None;
        let out = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| -> crate::Result<()> {
            let core = crate::analysis::core(&req.scenario)?;
            compute::slow_view(&req.scenario, &core, cached, &mut new_sweep, &cancelled, &mut |v| {
                send(tx, wake, Msg::Slow { id, view: v.clone() });
            })
        }));
        if let Some(sw) = new_sweep {
            cache = Some((key, sw));
        }
        match out {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                if !cancelled() {
                    send(tx, wake, Msg::SlowError { id, error: e.to_string() });
                }
            }
            Err(p) => send(tx, wake, Msg::SlowError { id, error: format!("internal error: {}", panic_text(p)) }),
        }
        if !slot.is_stale(id) {
            send(tx, wake, Msg::Idle { id, worker: Worker::Slow });
        }
    }
}
