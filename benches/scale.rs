//! Scale of the bound plus its full gradient: a table of times for N = 10^3..10^6 and
//! M = 10..500 (D = 4, 2 threads), and the peak resident memory of one evaluation at
//! N = 10^6, M = 100, D = 4 (measured in a fresh process, so that nothing else counts).
//!
//! - `cargo bench --bench scale`: the table (markdown), then the memory figure;
//! - `cargo bench --bench scale -- --one N M D`: one size in this process, with its peak
//!   resident memory (`VmHWM`).

mod common;

use common::{bound_grad_flops, pool, problem};
use gpstps_policies::Workspace;
use std::time::Instant;

const D: usize = 4;
const NS: [usize; 4] = [1_000, 10_000, 100_000, 1_000_000];
const MS: [usize; 5] = [10, 50, 100, 200, 500];

/// Seconds per evaluation (median of up to 5, fewer for the big sizes) on 2 threads.
fn time_one(n: usize, m: usize, d: usize) -> f64 {
    let (gp, data) = problem(n, m, d, 3);
    let pool = pool(2);
    let mut ws = Workspace::new();
    let work = bound_grad_flops(n, m);
    let reps = if work > 2e10 {
        1
    } else if work > 1e9 {
        3
    } else {
        5
    };
    pool.install(|| gp.bound_and_grad_with(&data, &mut ws).unwrap());
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let t0 = Instant::now();
            pool.install(|| gp.bound_and_grad_with(&data, &mut ws).unwrap());
            t0.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

/// Peak resident memory of this process in MiB, from /proc/self/status.
fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    if args.first().map(String::as_str) == Some("--one") {
        let p = |i: usize| -> usize { args[i].parse().expect("--one N M D") };
        let (n, m, d) = (p(1), p(2), p(3));
        let t = time_one(n, m, d);
        println!(
            "N = {n}, M = {m}, D = {d}: {t:.3} s per bound + gradient (2 threads), {:.1} GFLOP/s \
             of the O(N M^2) part, peak resident memory {:.0} MiB",
            bound_grad_flops(n, m) / t / 1e9,
            peak_rss_mib().unwrap_or(f64::NAN)
        );
        return;
    }
    println!("Bound plus full gradient, D = {D}, 2 threads, seconds per evaluation (GFLOP/s of the 4 N M^2 part):\n");
    print!("| N \\ M |");
    for m in MS {
        print!(" {m} |");
    }
    println!();
    println!("|---:|{}", "---:|".repeat(MS.len()));
    for n in NS {
        print!("| {n} |");
        for m in MS {
            // K_mn alone is 8 N M bytes: leave out what would not fit the 2 GiB budget.
            if n * m > 200_000_000 {
                print!(
                    " (K_mn {:.0} GiB) |",
                    (8 * n * m) as f64 / (1u64 << 30) as f64
                );
                continue;
            }
            let t = time_one(n, m, D);
            print!(" {t:.3e} ({:.0}) |", bound_grad_flops(n, m) / t / 1e9);
        }
        println!();
    }
    // The memory figure from a fresh process (this one has held the bigger sizes).
    let exe = std::env::current_exe().expect("own path");
    let out = std::process::Command::new(exe)
        .args(["--one", "1000000", "100", "4"])
        .output()
        .expect("run the memory measurement");
    println!("\n{}", String::from_utf8_lossy(&out.stdout).trim());
}
