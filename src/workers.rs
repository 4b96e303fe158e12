//! What a command asks of the machine: its worker threads (`--threads`), and the episodes
//! and memory of its runs, checked before any of them starts.

use anyhow::{bail, Context, Result};
use gpstps_core::config::Workload;
use indicatif::{HumanBytes, HumanCount};
use std::sync::Once;
use std::time::Duration;

/// Worker threads per core at most. The threads share the cores (results do not depend on
/// their number); more than a few per core only add stacks and switching, and thousands
/// of them take longer to start than a small run takes.
pub const MAX_THREADS_PER_CORE: usize = 4;

/// The least time an episode takes: the fastest whole episode measured here (CartPole-v1,
/// about 38 ticks with fitted GP policies: 12.4 µs, BENCHMARKS.md), rounded down. Times
/// estimated with it are lower bounds.
pub const FASTEST_EPISODE: Duration = Duration::from_micros(10);

/// The fastest the checkpoints are written, in bytes per second: a fast NVMe disk's
/// sequential writes (checkpoints are also synced, which is slower). Times estimated
/// with it are lower bounds.
pub const FASTEST_WRITE: u64 = 2_000_000_000;

/// The longest a command's runs may take, at least, before it asks for `--yes`.
pub const TIME_LIMIT: Duration = Duration::from_secs(24 * 3600);

/// The cores this process may use.
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The worker threads a command gets for `--threads` (all cores when `None`): at most
/// [`MAX_THREADS_PER_CORE`] per core, with a warning (once) when more were asked for.
pub fn worker_threads(threads: Option<usize>) -> Result<usize> {
    let cores = cores();
    let Some(asked) = threads else {
        return Ok(cores);
    };
    if asked == 0 {
        bail!("--threads must be at least 1");
    }
    let most = cores.saturating_mul(MAX_THREADS_PER_CORE);
    if asked <= most {
        return Ok(asked);
    }
    static WARNED: Once = Once::new();
    WARNED.call_once(|| {
        eprintln!(
            "warning: --threads {asked} is far above the {cores} cores here; using {most} \
             ({MAX_THREADS_PER_CORE} per core; the results do not depend on it)"
        );
    });
    Ok(most)
}

/// Start a rayon pool of [`worker_threads`] workers.
pub fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(worker_threads(threads)?)
        .build()
        .context("starting worker threads")
}

/// The machine's memory in bytes (the smaller of its RAM and this process's control-group
/// limit), or `None` when it cannot be read.
pub fn machine_memory() -> Option<u64> {
    let mut system = sysinfo::System::new();
    system.refresh_memory();
    let total = system.total_memory();
    let limit = system.cgroup_limits().map(|c| c.total_memory);
    let memory = limit.filter(|&l| l > 0).map_or(total, |l| l.min(total));
    (memory > 0).then_some(memory)
}

/// How a command's work is checked, and named in the messages that refuse it.
pub struct WorkloadCheck {
    /// The work, as the messages name it, e.g. `crane.toml, 20 runs`.
    pub what: String,
    /// What its memory is made of, for the message that refuses it.
    pub memory_of: &'static str,
    /// The counts to lower to fit (e.g. "seeds, iterations or eval_episodes").
    pub counts: &'static str,
    /// The worker threads it runs on.
    pub threads: usize,
    /// `--yes`: go ahead when it takes longer than [`TIME_LIMIT`].
    pub yes: bool,
}

/// Refuse `workload` before it starts when it needs more memory than the machine has
/// (whatever `--yes` says: it cannot finish), or when it would take longer than
/// [`TIME_LIMIT`] ([`check_time`]).
pub fn check_workload(workload: &Workload, check: &WorkloadCheck) -> Result<()> {
    check_memory(workload, check, machine_memory())?;
    check_time(workload, check)
}

/// Refuse `workload` when it would take longer than [`TIME_LIMIT`] unless `--yes`: the
/// longer of its episodes at [`FASTEST_EPISODE`] each on its threads and its checkpoints
/// at [`FASTEST_WRITE`].
pub fn check_time(workload: &Workload, check: &WorkloadCheck) -> Result<()> {
    if check.yes {
        return Ok(());
    }
    let simulating = simulation_time(workload.episodes, check.threads);
    let writing = writing_time(workload.checkpoint_bytes);
    let ask = |least: Duration, doing: String| {
        bail!(
            "{}: {doing} take at least {}, more than the {} hours that stps runs without \
             asking: pass --yes to run them anyway, or lower {}",
            check.what,
            rough(least),
            TIME_LIMIT.as_secs() / 3600,
            check.counts,
        )
    };
    if simulating > TIME_LIMIT && simulating >= writing {
        return ask(
            simulating,
            format!(
                "{} episodes to simulate on {} threads at {} µs an episode (the fastest episode \
                 measured, BENCHMARKS.md; most tasks are slower)",
                HumanCount(saturate(workload.episodes)),
                check.threads,
                FASTEST_EPISODE.as_micros(),
            ),
        );
    }
    if writing > TIME_LIMIT {
        return ask(
            writing,
            format!(
                "{} of checkpoints to write (each run's checkpoint after every iteration holds \
                 its learning curve so far) at {}/s",
                HumanBytes(saturate(workload.checkpoint_bytes)),
                HumanBytes(FASTEST_WRITE),
            ),
        );
    }
    Ok(())
}

/// Refuse `workload` when it needs more memory than a machine of `machine` bytes has
/// (`None`: unknown, nothing is refused).
pub fn check_memory(
    workload: &Workload,
    check: &WorkloadCheck,
    machine: Option<u64>,
) -> Result<()> {
    let Some(machine) = machine else {
        return Ok(());
    };
    if workload.memory > u128::from(machine) {
        bail!(
            "{}: needs at least {} of memory, more than this machine's {} (for {}): lower {}",
            check.what,
            HumanBytes(saturate(workload.memory)),
            HumanBytes(machine),
            check.memory_of,
            check.counts,
        );
    }
    Ok(())
}

/// `episodes` at [`FASTEST_EPISODE`] each, spread over `threads`, to whole seconds.
fn simulation_time(episodes: u128, threads: usize) -> Duration {
    seconds(episodes as f64 * FASTEST_EPISODE.as_secs_f64() / threads.max(1) as f64)
}

/// `bytes` at [`FASTEST_WRITE`], to whole seconds.
fn writing_time(bytes: u128) -> Duration {
    seconds(bytes as f64 / FASTEST_WRITE as f64)
}

fn seconds(s: f64) -> Duration {
    Duration::from_secs(s.min(u64::MAX as f64) as u64)
}

/// `d` to its two largest units, as humantime writes it: `5days 19h`, `2h 13m`.
fn rough(d: Duration) -> humantime::FormattedDuration {
    let s = d.as_secs();
    let unit = match s {
        0..3_600 => 1,
        3_600..86_400 => 60,
        86_400..2_630_016 => 3_600,
        _ => 86_400,
    };
    humantime::format_duration(Duration::from_secs(s / unit * unit))
}

fn saturate(n: u128) -> u64 {
    u64::try_from(n).unwrap_or(u64::MAX)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(yes: bool) -> WorkloadCheck {
        WorkloadCheck {
            what: "x.toml, 1 run".into(),
            memory_of: "their results",
            counts: "seeds",
            threads: 2,
            yes,
        }
    }

    #[test]
    fn thread_counts_are_capped_at_a_few_per_core() {
        let most = cores() * MAX_THREADS_PER_CORE;
        assert_eq!(worker_threads(Some(1)).unwrap(), 1);
        assert_eq!(worker_threads(Some(most)).unwrap(), most);
        assert_eq!(worker_threads(Some(most + 1)).unwrap(), most);
        assert_eq!(worker_threads(Some(usize::MAX)).unwrap(), most);
        assert_eq!(worker_threads(None).unwrap(), cores());
        assert!(worker_threads(Some(0)).is_err());
    }

    #[test]
    fn the_time_limit_is_a_count_of_episodes_per_thread() {
        // The episodes that take exactly the limit on 2 threads, and one thread's more.
        let at_limit = (TIME_LIMIT.as_secs_f64() / FASTEST_EPISODE.as_secs_f64()) as u128 * 2;
        let w = |episodes| Workload {
            runs: 1,
            episodes,
            ..Workload::default()
        };
        assert!(check_workload(&w(at_limit), &check(false)).is_ok());
        let over = w(at_limit + 2 * 3600 * 1_000_000 / FASTEST_EPISODE.as_micros());
        let err = check_workload(&over, &check(false))
            .unwrap_err()
            .to_string();
        assert!(err.contains("--yes") && err.contains("1day 1h"), "{err}");
        assert!(check_workload(&over, &check(true)).is_ok());
        assert!(check_workload(&w(u128::MAX), &check(true)).is_ok());
        // Checkpoints: a day of writing at the fastest disk, and an hour more.
        let day = u128::from(FASTEST_WRITE) * u128::from(TIME_LIMIT.as_secs());
        let writes = |checkpoint_bytes| Workload {
            checkpoint_bytes,
            ..Workload::default()
        };
        assert!(check_time(&writes(day), &check(false)).is_ok());
        let extra = u128::from(FASTEST_WRITE) * 3600;
        let err = check_time(&writes(day + extra), &check(false))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("of checkpoints") && err.contains("1day 1h"),
            "{err}"
        );
    }

    #[test]
    fn memory_beyond_the_machine_is_refused_even_with_yes() {
        let w = Workload {
            runs: 1,
            episodes: 1,
            memory: 1 << 30,
            checkpoint_bytes: 0,
        };
        assert!(check_memory(&w, &check(true), Some(1 << 30)).is_ok());
        let err = check_memory(&w, &check(true), Some((1 << 30) - 1))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("1.00 GiB") && err.contains("lower seeds"),
            "{err}"
        );
        assert!(check_memory(&w, &check(true), None).is_ok());
        assert!(machine_memory().is_some_and(|m| m > 1 << 20));
    }
}
