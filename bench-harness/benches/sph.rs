//! Fluid step throughput: dam breaks of 50k and 200k particles per solver (all at a fixed
//! 5e-4 s, so DFSPH's larger steps are not counted here), on 1 and 2
//! threads, with the split of each step between neighbour search, densities, forces and
//! the collision pass; and the dam break that `bench-harness/splash/` runs in SPlisHSPlasH.

use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use scene::SolverChoice;
use scene::dam_break::DamBreak;
use sph_core::{DfsphParams, Muller2003Params, Simulation, StepTimings, TimeStep, Vector, WcsphParams};

/// Steps run before timing, so the block is moving and the neighbour lists are warm.
const WARM_UP_STEPS: usize = 20;

fn scene(block: [usize; 3], solver: SolverChoice) -> DamBreak {
    DamBreak {
        block,
        solver,
        time_step: TimeStep::Fixed(5e-4),
        ..DamBreak::cube(block[0])
    }
}

/// Times `iters` steps of a simulation that keeps running between samples, and adds the
/// per-phase timings to `split`.
fn time_steps(
    pool: &rayon::ThreadPool,
    sim: &mut Simulation,
    iters: u64,
    split: &mut (StepTimings, u64),
) -> Duration {
    pool.install(|| {
        let start = Instant::now();
        for _ in 0..iters {
            let r = sim.step().expect("the dam break stays stable");
            split.0.add(&r.timings);
            split.1 += 1;
        }
        start.elapsed()
    })
}

fn print_split(id: &str, split: &(StepTimings, u64), particles: usize) {
    let (t, n) = split;
    if *n == 0 {
        // Filtered out by the command line.
        return;
    }
    let total = t.total();
    let pct = |x: f64| 100.0 * x / total;
    println!(
        "split {id}: {:.3} M particle-steps/s over {n} steps; neighbours {:.0}%, density {:.0}%, \
         forces {:.0}%, collision {:.0}%, other {:.0}%",
        *n as f64 * particles as f64 / total / 1e6,
        pct(t.neighbours),
        pct(t.density),
        pct(t.forces),
        pct(t.collision),
        pct(t.other)
    );
}

fn dam_break(c: &mut Criterion) {
    let mut group = c.benchmark_group("sph/dam_break");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(6));
    // 37³ = 50,653 and 74 x 66 x 40 = 195,360 particles in a 4 m x 3 m x 1.6 m box.
    for block in [[37, 37, 37], [74, 66, 40]] {
        let n: usize = block.iter().product();
        group.throughput(Throughput::Elements(n as u64));
        for solver in [
            SolverChoice::Muller2003(Muller2003Params::default()),
            SolverChoice::Wcsph(WcsphParams::default()),
            SolverChoice::Dfsph(DfsphParams::default()),
        ] {
            for threads in [1, 2] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .expect("pool");
                let mut sim = scene(block, solver).build().expect("scene");
                let mut warm = (StepTimings::default(), 0);
                time_steps(&pool, &mut sim, WARM_UP_STEPS as u64, &mut warm);
                let id = format!("{}/{n}/{threads}t", solver.name());
                let mut split = (StepTimings::default(), 0);
                group.bench_function(BenchmarkId::from_parameter(&id), |b| {
                    b.iter_custom(|iters| time_steps(&pool, &mut sim, iters, &mut split))
                });
                print_split(&id, &split, n);
            }
        }
    }
    group.finish();
}

/// SPlisHSPlasH's dam break as `bench-harness/splash/run.sh --method wcsph
/// --particles-per-side 34` sets it: 39,304 particles of radius 0.02 m, support 0.08 m,
/// the Tait stiffness 50,000 Pa (a speed of sound of 18.7 m/s), dt 5e-4 s, 2 threads.
fn splash_equivalent(c: &mut Criterion) {
    let mut group = c.benchmark_group("sph/splash_equivalent");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(6));
    let n = 34usize.pow(3);
    group.throughput(Throughput::Elements(n as u64));
    let solver = SolverChoice::Wcsph(WcsphParams {
        sound_speed: (7.0f64 * 50_000.0 / 1000.0).sqrt(),
        ..WcsphParams::default()
    });
    let mut s = scene([34; 3], solver);
    s.container = Vector::new(4.0, 3.0, 1.6);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("pool");
    let mut sim = s.build().expect("scene");
    let mut warm = (StepTimings::default(), 0);
    time_steps(&pool, &mut sim, WARM_UP_STEPS as u64, &mut warm);
    let mut split = (StepTimings::default(), 0);
    group.bench_function("wcsph/39304/2t", |b| {
        b.iter_custom(|iters| time_steps(&pool, &mut sim, iters, &mut split))
    });
    print_split("splash_equivalent wcsph/39304/2t", &split, n);
    group.finish();
}

criterion_group!(benches, dam_break, splash_equivalent);
criterion_main!(benches);
