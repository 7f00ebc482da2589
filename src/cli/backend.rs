//! What the long commands share: opening a backend, progress bars on
//! stderr and the Ctrl-C flag.

use std::sync::Arc;

use isdlab::engine::open::{open_backend, Announce, Backend};
use isdlab::engine::EngineError;

use super::args::BackendName;
use super::failure::Failure;

pub fn new_bar(label: &str) -> Option<indicatif::ProgressBar> {
    styled_bar(
        label,
        "{prefix} [{bar:40}] {percent:>3}% {elapsed_precise} eta {eta}",
    )
}

/// A bar on stderr in `template` (none off a terminal).
pub fn styled_bar(label: &str, template: &str) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(1);
    if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix(label.to_string());
    Some(bar)
}

/// What moves `bar` to (done, total), clearing it when done.
pub fn mover(bar: indicatif::ProgressBar) -> impl Fn(u64, u64) + Send + Sync {
    move |done, total| {
        bar.set_length(total);
        bar.set_position(done);
        if done >= total {
            bar.finish_and_clear();
        }
    }
}

pub fn cpu_progress(label: &str) -> Option<isdlab::engine::cpu::LaneProgress> {
    let m = mover(new_bar(label)?);
    Some(Arc::new(move |done: usize, total: usize| {
        m(done as u64, total as u64)
    }))
}

pub fn gpu_progress(label: &str) -> Option<Box<dyn FnMut(isdlab::engine::gpu::Progress) + Send>> {
    let m = mover(new_bar(label)?);
    Some(Box::new(move |p: isdlab::engine::gpu::Progress| {
        m(p.lane_steps_done, p.lane_steps_total)
    }))
}

/// Opens `cpu`, `gpu` or `auto` (see `isdlab::engine::open`) for batches of
/// about `batch_lanes` lanes; `auto` says what it chose on stderr.
pub fn open(
    name: BackendName,
    threads: Option<usize>,
    batch_lanes: usize,
) -> Result<Backend, Failure> {
    let announce: Announce = Box::new(|line: &str| eprintln!("isdlab: {line}"));
    open_backend(name.kind(), threads, Some(announce), batch_lanes).map_err(|e| match e {
        EngineError::Gpu(g) => Failure::failed(format!("--backend {}: {g}", name.name())),
        other => Failure::from(other),
    })
}

/// Shows progress bars on stderr (only when it is a terminal).
pub fn show_progress(backend: &mut Backend, label: &str) {
    backend.set_progress(cpu_progress(label), gpu_progress(label));
}

/// A flag that Ctrl-C (SIGINT) sets: long commands stop after their
/// current batch or generation, write their checkpoint and say how to
/// resume. A second Ctrl-C ends the process at once.
pub fn interrupt_flag() -> std::sync::Arc<std::sync::atomic::AtomicBool> {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::{Arc, OnceLock};
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        let _ = ctrlc::set_handler(move || {
            if f.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
            eprintln!(
                "isdlab: interrupted; stopping after the current batch (Ctrl-C again to quit now)"
            );
        });
        flag
    })
    .clone()
}

pub fn generation_bar(quiet: bool) -> Option<Box<dyn FnMut(usize, usize)>> {
    if quiet {
        return None;
    }
    let m = mover(styled_bar(
        "optimize",
        "{prefix} generation {pos}/{len} [{bar:40}] {elapsed_precise} eta {eta}",
    )?);
    Some(Box::new(move |g: usize, total: usize| {
        m(g as u64, total as u64)
    }))
}
