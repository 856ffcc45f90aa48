//! Property tests of every parser that reads a user's file: arbitrary bytes and damaged
//! copies of a valid file never panic and are refused by name, and what a writer writes
//! reads back as it was.
//!
//! Each property runs a fixed number of cases from a fixed seed, so a run is the same on
//! every machine; a failure prints the smallest input proptest found.

use std::path::{Path, PathBuf};

use proptest::collection::vec;
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use rstest::rstest;
use scene::run::{self, Flow, RunOptions};
use sdf_grid::{FieldKind, GridSpec, SdfGrid, TriMesh};
use sph_core::{Point, Snapshot, Vector};

/// Cases of every property: enough to reach the deeper branches, few enough for seconds.
const CASES: u32 = 256;

/// Runs `test` on `CASES` values of `strategy`, seeded from `name` so that every property
/// draws its own fixed sequence.
fn check<S: Strategy>(name: &str, strategy: S, test: impl Fn(S::Value) -> Result<(), TestCaseError>) {
    let config = Config {
        cases: CASES,
        failure_persistence: None,
        max_shrink_iters: 512,
        ..Config::default()
    };
    let mut seed = [0u8; 32];
    for (i, b) in name.bytes().enumerate() {
        seed[i % 32] = seed[i % 32].wrapping_mul(31).wrapping_add(b);
    }
    let mut runner = TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &seed));
    if let Err(e) = runner.run(&strategy, test) {
        panic!("{name}: {e}");
    }
}

/// A fresh scratch directory for one property.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("thinwall-parsers-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Values that parsers meet at the edges of their number types.
const EXTREME_TEXT: &[&str] = &[
    "NaN",
    "nan",
    "inf",
    "-inf",
    "Infinity",
    "1e308",
    "-1e308",
    "1e309",
    "-0",
    "-0.0",
    "1e-320",
    "0",
    "-1",
    "4294967296",
    "18446744073709551616",
    "99999999999999999999999999999",
];

/// The same extremes as little-endian words, for binary formats.
fn extreme_words() -> Vec<[u8; 8]> {
    let mut w: Vec<[u8; 8]> = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1e308,
        -0.0,
        f64::MIN_POSITIVE / 4.0,
    ]
    .iter()
    .map(|x| x.to_le_bytes())
    .collect();
    w.extend([u64::MAX, u64::MAX / 2, 1 << 32, 0].map(u64::to_le_bytes));
    w.push([0xff, 0xff, 0xff, 0xff, 0, 0, 0, 0]);
    w.push([0, 0, 0x80, 0x7f, 0, 0, 0x80, 0xff]);
    w
}

/// One change to a file.
#[derive(Clone, Debug)]
enum Mutation {
    /// Flip one bit.
    Flip(Index, u8),
    /// Cut the file short.
    Truncate(Index),
    /// Insert bytes.
    Insert(Index, Vec<u8>),
    /// Delete up to this many bytes.
    Delete(Index, usize),
    /// Replace a number of a text file by an extreme value.
    Number(Index, &'static str),
    /// Overwrite eight bytes (or fewer at the end) by an extreme word.
    Word(Index, [u8; 8]),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<Index>(), 0u8..8).prop_map(|(i, b)| Mutation::Flip(i, b)),
        any::<Index>().prop_map(Mutation::Truncate),
        (any::<Index>(), vec(any::<u8>(), 1..5)).prop_map(|(i, b)| Mutation::Insert(i, b)),
        (any::<Index>(), 1usize..9).prop_map(|(i, n)| Mutation::Delete(i, n)),
        (any::<Index>(), proptest::sample::select(EXTREME_TEXT)).prop_map(|(i, v)| Mutation::Number(i, v)),
        (any::<Index>(), proptest::sample::select(extreme_words())).prop_map(|(i, w)| Mutation::Word(i, w)),
    ]
}

/// Byte ranges of the numbers of a text: a digit run with its sign, point and exponent.
fn numbers(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let starts = bytes[i].is_ascii_digit()
            || (bytes[i] == b'-' && bytes.get(i + 1).is_some_and(u8::is_ascii_digit));
        if starts {
            let begin = i;
            i += 1;
            while i < bytes.len() && (bytes[i].is_ascii_digit() || b".eE+-".contains(&bytes[i])) {
                i += 1;
            }
            out.push((begin, i));
        } else {
            i += 1;
        }
    }
    out
}

fn apply(mut bytes: Vec<u8>, mutations: &[Mutation]) -> Vec<u8> {
    for m in mutations {
        let len = bytes.len();
        match m {
            Mutation::Flip(i, bit) if len > 0 => bytes[i.index(len)] ^= 1 << bit,
            Mutation::Truncate(i) => bytes.truncate(i.index(len + 1)),
            Mutation::Insert(i, b) => {
                let at = i.index(len + 1);
                bytes.splice(at..at, b.iter().copied());
            }
            Mutation::Delete(i, n) if len > 0 => {
                let at = i.index(len);
                bytes.drain(at..(at + n).min(len));
            }
            Mutation::Number(i, v) => {
                let spans = numbers(&bytes);
                if !spans.is_empty() {
                    let (a, b) = spans[i.index(spans.len())];
                    bytes.splice(a..b, v.bytes());
                }
            }
            Mutation::Word(i, w) if len > 0 => {
                let at = i.index(len);
                let end = (at + 8).min(len);
                bytes[at..end].copy_from_slice(&w[..end - at]);
            }
            _ => {}
        }
    }
    bytes
}

/// Arbitrary bytes, half of them valid UTF-8 so that text formats get past decoding.
fn arbitrary() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        vec(any::<u8>(), 0..512),
        any::<String>().prop_map(String::into_bytes),
    ]
}

/// Damaged copies of `valid`: one to four mutations.
fn damaged(valid: Vec<u8>) -> impl Strategy<Value = Vec<u8>> {
    vec(mutation(), 1..5).prop_map(move |m| apply(valid.clone(), &m))
}

/// Replaces the CRC-32 that ends `bytes` by that of the rest, so that a damaged file
/// reaches the parser behind the checksum.
fn fix_crc(mut bytes: Vec<u8>) -> Vec<u8> {
    if bytes.len() >= 4 {
        let n = bytes.len() - 4;
        let crc = crc32fast::hash(&bytes[..n]);
        bytes[n..].copy_from_slice(&crc.to_le_bytes());
    }
    bytes
}

/// `parse` of `bytes` written to `path` either succeeds or fails with a message that
/// names `path`'s file.
fn refused_by_name<T, E: std::fmt::Display>(
    path: &Path,
    bytes: &[u8],
    parse: impl Fn(&Path) -> Result<T, E>,
) -> Result<(), TestCaseError> {
    std::fs::write(path, bytes).unwrap();
    if let Err(e) = parse(path) {
        let message = e.to_string();
        let name = path.file_name().unwrap().to_str().unwrap();
        prop_assert!(
            message.contains(name),
            "the error does not name {name}: {message}"
        );
    }
    Ok(())
}

/// Arbitrary bytes and damaged copies of `valid`, as the file `name`, pass
/// [`refused_by_name`].
fn fuzz_file<T, E: std::fmt::Display>(
    name: &str,
    valid: &[u8],
    parse: impl Fn(&Path) -> Result<T, E> + Copy,
) {
    let stem = name.replace('.', "-");
    let d = scratch(&stem);
    let path = d.join(name);
    parse(&{
        std::fs::write(&path, valid).unwrap();
        path.clone()
    })
    .unwrap_or_else(|e| panic!("the valid {name} is refused: {e}"));
    check(&format!("{stem}-arbitrary"), arbitrary(), |b| {
        refused_by_name(&path, &b, parse)
    });
    check(&format!("{stem}-damaged"), damaged(valid.to_vec()), |b| {
        refused_by_name(&path, &b, parse)
    });
}

const BODY: &str = r#"{
  "shape": {"kind": "sphere", "center": [0, 0, 0], "radius": 0.2},
  "thickness": 0.01,
  "cell_size": 0.05,
  "restitution": 0.5,
  "friction": 0.1,
  "domain": {"min": [-0.4, -0.4, -0.4], "max": [0.4, 0.4, 0.4]},
  "motion": {"constant": {"linear_velocity": [0, 1, 0]}}
}"#;

/// A small scene: a block of 64 particles above a floor, two frames.
const SCENE: &str = r#"{
  "name": "small",
  "solver": {"name": "dfsph"},
  "spacing": 0.05,
  "time_step": {"fixed": 0.01},
  "duration": 0.04,
  "domain": {"min": [-0.3, -0.3, -0.3], "max": [0.3, 0.4, 0.3]},
  "fluid": [{"min": [-0.1, 0.0, -0.1], "max": [0.1, 0.2, 0.1]}],
  "bodies": [
    {"name": "floor", "shape": {"kind": "plane", "point": [0, -0.05, 0], "normal": [0, 1, 0]},
     "cell_size": 0.05, "domain": {"min": [-0.3, -0.3, -0.3], "max": [0.3, 0.4, 0.3]}}
  ],
  "output": {"frame_rate": 50, "formats": ["vtk"]}
}"#;

#[test]
fn scene_files_never_panic_and_are_refused_by_name() {
    fuzz_file("scene.json", SCENE.as_bytes(), scene::LoadedScene::load);
}

#[test]
fn body_files_never_panic_and_are_refused_by_name() {
    fuzz_file("body.json", BODY.as_bytes(), scene::body::load_body);
}

/// A closed tetrahedron.
const OBJ: &str = "# a tetrahedron\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1.5e-1\nvn 0 0 1\n\
                   f 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n";

#[test]
fn obj_files_never_panic_and_are_refused_by_name() {
    fuzz_file("mesh.obj", OBJ.as_bytes(), scene::io::load_mesh);
    // The codec over a stream, without the file checks above it.
    check("obj-stream", damaged(OBJ.as_bytes().to_vec()), |b| {
        if let Err(e) = TriMesh::read_obj(&b[..]) {
            prop_assert!(!e.to_string().is_empty());
        }
        Ok(())
    });
}

const ASCII_STL: &str = "solid t\nfacet normal 0 0 -1\nouter loop\nvertex 0 0 0\nvertex 0 1 0\n\
                         vertex 1 0 0\nendloop\nendfacet\nfacet normal 0 -1 0\nouter loop\n\
                         vertex 0 0 0\nvertex 1 0 0\nvertex 0 0 1\nendloop\nendfacet\nendsolid t\n";

fn binary_stl() -> Vec<u8> {
    let m = TriMesh::icosphere(Point::origin(), 0.5, 0).unwrap();
    let mut b = Vec::new();
    m.write_stl(&mut b).unwrap();
    b
}

#[test]
fn stl_files_never_panic_and_are_refused_by_name() {
    fuzz_file("ascii.stl", ASCII_STL.as_bytes(), scene::io::load_mesh);
    fuzz_file("binary.stl", &binary_stl(), scene::io::load_mesh);
    check("stl-stream", damaged(binary_stl()), |b| {
        if let Err(e) = TriMesh::read_stl(std::io::Cursor::new(b)) {
            prop_assert!(!e.to_string().is_empty());
        }
        Ok(())
    });
}

/// The collide CSV as `thinwall collide` reads it: text first, then rows.
fn read_particles(path: &Path) -> anyhow::Result<scene::probe::ParticleTable> {
    let text = std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    Ok(scene::probe::parse_particles(&text, path)?)
}

#[test]
fn collide_csv_files_never_panic_and_are_refused_by_name() {
    let csv = "x,y,z,vx,vy,vz\n-4,4.1,0,5,-5,0\n\n-3,5,0,1,0,0\n1e-3, 2.5E2 ,-0,0,0,1\n";
    fuzz_file("in.csv", csv.as_bytes(), read_particles);
    // Every accepted row is finite: a value the parser lets through is one a pass can use.
    let d = scratch("csv-finite");
    let path = d.join("in.csv");
    check("csv-finite", damaged(csv.as_bytes().to_vec()), |b| {
        std::fs::write(&path, &b).unwrap();
        if let Ok(t) = read_particles(&path) {
            let finite = t.positions.iter().all(|p| p.iter().all(|c| c.is_finite()))
                && t.velocities.iter().all(|v| v.iter().all(|c| c.is_finite()));
            prop_assert!(finite, "{t:?}");
            prop_assert_eq!(t.lines.len(), t.positions.len());
        }
        Ok(())
    });
}

fn grid(dims: [usize; 3], values: Vec<f64>) -> SdfGrid {
    let spec = GridSpec::new(Point::new(-0.5, 0.25, 1e-3), 0.125, dims).unwrap();
    SdfGrid::from_values(spec, FieldKind::Signed, values).unwrap()
}

fn cache_bytes() -> Vec<u8> {
    let g = grid([3, 2, 2], (0..12).map(|i| i as f64 * 0.1 - 0.5).collect());
    let mut b = Vec::new();
    sdf_grid::cache::write_grid(&g, &serde_json::json!({"source": "test", "n": 3}), &mut b).unwrap();
    b
}

#[test]
fn sdf_cache_files_never_panic_and_are_refused_by_name() {
    fuzz_file("grid.twsdf", &cache_bytes(), scene::io::load_grid);
    // Damage behind a checksum made to match reaches the header and the values.
    let d = scratch("cache-crc");
    let path = d.join("grid.twsdf");
    check("cache-crc-fixed", damaged(cache_bytes()).prop_map(fix_crc), |b| {
        refused_by_name(&path, &b, scene::io::load_grid)
    });
}

#[test]
fn sdf_caches_round_trip_exactly() {
    let d = scratch("cache-round");
    let path = d.join("grid.twsdf");
    let strategy = ([2usize..5, 2usize..5, 2usize..5], any::<bool>(), any::<String>()).prop_flat_map(
        |(dims, signed, note)| {
            let n = dims.iter().product::<usize>();
            let value = prop_oneof![-1e300..1e300f64, Just(-0.0), Just(f64::MIN_POSITIVE / 8.0)];
            (Just(dims), Just(signed), Just(note), vec(value, n))
        },
    );
    check("cache-round", strategy, |(dims, signed, note, values)| {
        let spec = GridSpec::new(Point::new(0.1, -2.0, 3.5), 0.07, dims).unwrap();
        let kind = if signed {
            FieldKind::Signed
        } else {
            FieldKind::Unsigned
        };
        let values = if signed {
            values
        } else {
            values.into_iter().map(f64::abs).collect()
        };
        let Ok(g) = SdfGrid::from_values(spec, kind, values) else {
            return Ok(());
        };
        let meta = serde_json::json!({"note": note});
        scene::io::save_grid(&path, &g, &meta).unwrap();
        let (back, back_meta) = scene::io::load_grid(&path).unwrap();
        prop_assert_eq!(back_meta, meta);
        prop_assert_eq!(back.spec(), g.spec());
        prop_assert_eq!(back.kind(), g.kind());
        let bits = |g: &SdfGrid| g.values().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        prop_assert_eq!(bits(&back), bits(&g));
        Ok(())
    });
}

/// A run of [`SCENE`] stopped after its first step, for its checkpoint. The checkpoint's
/// wall-clock figures and directory are set to fixed values, so that the same mutations
/// meet the same bytes on every machine and in every run.
fn stopped_run(dir: &Path) {
    let scene =
        scene::LoadedScene::from_text(SCENE.to_string(), Path::new("small.json"), Path::new(".")).unwrap();
    let mut stop = |_: &run::Progress| Flow::Stop;
    let s = run::run(&scene, dir, RunOptions::default(), &mut stop).unwrap();
    assert_eq!(s.status, "interrupted");
    let path = dir.join(run::CHECKPOINT_FILE);
    let (snapshot, mut state): (Snapshot, serde_json::Value) = scene::checkpoint::read(&path).unwrap();
    state["base"] = "/".into();
    zero(&mut state["wall_seconds"]);
    zero(&mut state["totals"]["timings"]);
    scene::checkpoint::write(&path, &snapshot, &state).unwrap();
}

/// Sets every number in `v` to zero.
fn zero(v: &mut serde_json::Value) {
    use serde_json::Value;
    match v {
        Value::Number(_) => *v = Value::from(0.0),
        Value::Array(a) => a.iter_mut().for_each(zero),
        Value::Object(o) => o.values_mut().for_each(zero),
        _ => {}
    }
}

/// Resumes a copy of the run in `from` with `checkpoint` as its checkpoint, for one step.
fn resume_with(from: &Path, to: &Path, checkpoint: &[u8]) -> scene::Result<run::Summary> {
    let _ = std::fs::remove_dir_all(to);
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let p = entry.unwrap().path();
        std::fs::copy(&p, to.join(p.file_name().unwrap())).unwrap();
    }
    std::fs::write(to.join(run::CHECKPOINT_FILE), checkpoint).unwrap();
    run::resume(to, &mut |_| Flow::Stop)
}

#[test]
fn checkpoints_never_panic_and_are_refused_by_name() {
    let d = scratch("checkpoint");
    let (good_dir, copy) = (d.join("good"), d.join("copy"));
    stopped_run(&good_dir);
    let good = std::fs::read(good_dir.join(run::CHECKPOINT_FILE)).unwrap();
    resume_with(&good_dir, &copy, &good).unwrap();
    let named = |r: scene::Result<run::Summary>| {
        match r {
            // A checkpoint that reads and restores, but with a state the solver cannot
            // step, fails as a run's step does (`thinwall run --resume` names the run).
            Ok(_) | Err(scene::SceneError::Sph(_)) => {}
            Err(e) => {
                let message = e.to_string();
                prop_assert!(message.contains(copy.to_str().unwrap()), "{message}");
            }
        }
        Ok(())
    };
    check("checkpoint-arbitrary", arbitrary(), |b| {
        named(resume_with(&good_dir, &copy, &b))
    });
    check("checkpoint-damaged", damaged(good.clone()), |b| {
        named(resume_with(&good_dir, &copy, &b))
    });
    check("checkpoint-crc-fixed", damaged(good).prop_map(fix_crc), |b| {
        named(resume_with(&good_dir, &copy, &b))
    });
}

#[test]
fn checkpoints_round_trip_exactly() {
    let d = scratch("checkpoint-round");
    let path = d.join("c.bin");
    let strategy = (0usize..6).prop_flat_map(|n| {
        let any_f = any::<f64>();
        let finite = -1e300..1e300f64;
        (
            (finite.clone(), any::<u64>(), any::<bool>(), any::<u32>()),
            vec([any_f, any_f, any_f], n),
            vec([any_f, any_f, any_f], n),
            vec(any_f, n),
            vec(any::<u32>(), n),
            vec(vec(any_f, 0..4), 0..3),
            (
                vec(finite.clone(), 0..3),
                vec((finite.clone(), any::<u32>()), 0..2),
                any::<String>(),
                vec(finite, 0..27),
            ),
        )
    });
    check(
        "checkpoint-round",
        strategy,
        |((time, steps, prepared, next_id), p, v, rho, ids, state, (emitters, pending, solver, bodies))| {
            let snapshot = Snapshot {
                time,
                steps,
                prepared,
                next_id,
                positions: p.iter().map(|c| Point::from(*c)).collect(),
                velocities: v.iter().map(|c| Vector::from(*c)).collect(),
                densities: rho,
                ids,
                emitters,
                solver,
                solver_state: state,
                pending_steps: pending,
                hold: None,
                boundary_state: bodies,
            };
            let run_state = serde_json::json!({"frames": [0.0, 0.02], "name": "x"});
            scene::checkpoint::write(&path, &snapshot, &run_state).unwrap();
            let (back, back_run): (Snapshot, serde_json::Value) = scene::checkpoint::read(&path).unwrap();
            prop_assert_eq!(back_run, run_state);
            // Bit patterns, so that NaNs compare as written.
            prop_assert_eq!(snapshot_bits(&back), snapshot_bits(&snapshot));
            Ok(())
        },
    );
}

/// Lengths and counts far beyond what the file holds, behind a checksum made to match, are
/// refused by name before anything is allocated for them.
#[test]
fn checkpoint_counts_beyond_the_file_are_refused() {
    let path = scratch("checkpoint-counts").join("c.bin");
    let snapshot = Snapshot {
        time: 0.5,
        steps: 3,
        prepared: true,
        next_id: 2,
        positions: vec![Point::new(0.0, 1.0, 2.0), Point::new(3.0, 4.0, 5.0)],
        velocities: vec![Vector::zeros(); 2],
        densities: vec![1000.0; 2],
        ids: vec![0, 1],
        emitters: vec![],
        solver: "dfsph".into(),
        solver_state: vec![vec![1.0, 2.0]],
        pending_steps: vec![],
        hold: None,
        boundary_state: vec![],
    };
    scene::checkpoint::write(&path, &snapshot, &()).unwrap();
    let good = std::fs::read(&path).unwrap();
    let word = |at: usize| u64::from_le_bytes(good[at..at + 8].try_into().unwrap());
    // The layout of `scene::checkpoint`: magic and version, then the header's length.
    let header = 14 + 4;
    let particles = header + 8 + word(header) as usize;
    let arrays = particles + 8 + 60 * word(particles) as usize;
    for at in [header, particles, arrays, arrays + 8] {
        for count in [u64::MAX, u64::MAX / 8, 1 << 40, word(at) + 1] {
            let mut b = good.clone();
            b[at..at + 8].copy_from_slice(&count.to_le_bytes());
            std::fs::write(&path, fix_crc(b)).unwrap();
            let e = scene::checkpoint::read::<()>(&path).unwrap_err().to_string();
            assert!(e.contains("c.bin: "), "{count} at byte {at}: {e}");
        }
    }
}

/// A change to a checkpoint's snapshot and runner state.
type Edit = fn(&mut Snapshot, &mut serde_json::Value);

/// `edit` as an [`Edit`], so that a case's closure needs no types.
fn change(edit: Edit) -> Edit {
    edit
}

/// A checkpoint whose checksum matches but whose contents no run of its scene could have
/// written is refused on resume, naming the file, the field and what is wrong, before it
/// is stepped (where it would fail as a step fails, naming neither).
#[rstest]
#[case::position_far_away(change(|s, _| s.positions[3].x = 1e300), "positions", "particle 3 (id ")]
#[case::position_past_the_domain(change(|s, _| s.positions[0].y = 0.41), "positions", "outside the domain")]
#[case::negative_time(change(|s, _| s.time = -1.0), "time", "-1 s is outside the run's [0, 0.05 s]")]
#[case::huge_time(change(|s, _| s.time = 1e300), "time", "outside the run's")]
#[case::steps_past_the_duration(change(|s, _| s.steps = 1_000_000), "steps", "1000000 steps cannot reach t = 0.02 s")]
#[case::too_few_steps(change(|s, _| s.steps = 1), "steps", "1 steps cannot reach")]
#[case::huge_velocity(change(|s, _| s.velocities[5].y = -1e200), "velocities", "faster than the run's bound")]
#[case::negative_density(change(|s, _| s.densities[0] = -1.0), "densities", "outside [0, 1e6]")]
#[case::huge_density(change(|s, _| s.densities[0] = 1e300), "densities", "1e300 kg/m³")]
#[case::pending_step(change(|s, _| s.pending_steps = vec![(1e300, 1)]), "pending_steps", "1e300 s")]
#[case::frame_times(change(|_, r| r["frame_times"] = serde_json::json!([0.0, 0.5])), "frame_times", "do not ascend")]
#[case::leaked_ids(change(|_, r| r["leaked_ids"] = serde_json::json!([[4000000000u32]])), "leaked_ids", "4000000000")]
#[case::leak_lists(change(|_, r| r["leaked_ids"] = serde_json::json!([[], []])), "leaked_ids", "2 lists")]
#[case::totals(change(|_, r| r["totals"]["escaped"] = 1_000_000.into()), "totals", "1000000 escaped")]
fn absurd_checkpoint_contents_are_refused_by_name(
    #[case] edit: Edit,
    #[case] field: &str,
    #[case] needle: &str,
) {
    let dir = scratch(&format!("checkpoint-absurd-{field}-{}", needle.len()));
    let scene =
        scene::LoadedScene::from_text(SCENE.to_string(), Path::new("small.json"), Path::new(".")).unwrap();
    let mut stop = |p: &run::Progress| if p.steps == 2 { Flow::Stop } else { Flow::Continue };
    run::run(&scene, &dir, RunOptions::default(), &mut stop).unwrap();
    let path = dir.join(run::CHECKPOINT_FILE);
    let (mut snapshot, mut state): (Snapshot, serde_json::Value) = scene::checkpoint::read(&path).unwrap();
    assert_eq!((snapshot.steps, snapshot.time), (2, 0.02));
    edit(&mut snapshot, &mut state);
    scene::checkpoint::write(&path, &snapshot, &state).unwrap();
    let e = run::resume(&dir, &mut |_| Flow::Continue).unwrap_err();
    let e = e.to_string();
    assert!(
        e.starts_with(&format!("{}: field `{field}`: ", path.display())) && e.contains(needle),
        "{e}"
    );
}

/// Every number of a snapshot as its bits, with its counts and names.
fn snapshot_bits(s: &Snapshot) -> (Vec<u64>, Vec<u32>, String, bool) {
    let mut f = vec![s.time.to_bits(), s.steps];
    f.extend(
        s.positions
            .iter()
            .flat_map(|p| p.iter().map(|c| c.to_bits()).collect::<Vec<_>>()),
    );
    f.extend(
        s.velocities
            .iter()
            .flat_map(|v| v.iter().map(|c| c.to_bits()).collect::<Vec<_>>()),
    );
    f.extend(s.densities.iter().map(|d| d.to_bits()));
    for a in &s.solver_state {
        f.push(a.len() as u64);
        f.extend(a.iter().map(|x| x.to_bits()));
    }
    f.extend(s.emitters.iter().map(|e| e.to_bits()));
    f.push(s.boundary_state.len() as u64);
    f.extend(s.boundary_state.iter().map(|x| x.to_bits()));
    f.extend(
        s.pending_steps
            .iter()
            .flat_map(|(dt, n)| [dt.to_bits(), u64::from(*n)]),
    );
    let mut ids = s.ids.clone();
    ids.push(s.next_id);
    (f, ids, s.solver.clone(), s.prepared)
}

/// Meshes from a few vertices on a coarse lattice, so that some are closed, some open and
/// some degenerate; coordinates are exact in `f32`, as STL stores them.
fn mesh() -> impl Strategy<Value = Option<TriMesh>> {
    (4usize..9).prop_flat_map(|n| {
        let coordinate = (-8i32..8).prop_map(|k| k as f64 * 0.125);
        (
            vec([coordinate.clone(), coordinate.clone(), coordinate], n),
            vec([0..n as u32, 0..n as u32, 0..n as u32], 1..10),
        )
            .prop_map(|(v, t)| TriMesh::new(v.into_iter().map(Point::from).collect(), t).ok())
    })
}

#[test]
fn meshes_round_trip_through_obj_and_stl() {
    check("mesh-round", mesh(), |m| {
        let Some(m) = m else { return Ok(()) };
        let mut obj = Vec::new();
        m.write_obj(&mut obj).unwrap();
        let back = TriMesh::read_obj(&obj[..]).unwrap();
        // The OBJ reader numbers vertices in the order the faces use them.
        prop_assert_eq!(back.triangles().len(), m.triangles().len());
        for t in 0..m.triangles().len() {
            prop_assert_eq!(back.triangle(t), m.triangle(t));
        }
        let mut stl = Vec::new();
        m.write_stl(&mut stl).unwrap();
        let back = TriMesh::read_stl(std::io::Cursor::new(stl)).unwrap();
        // STL lists corners, not shared vertices: the triangles' corners come back.
        prop_assert_eq!(back.triangles().len(), m.triangles().len());
        for t in 0..m.triangles().len() {
            prop_assert_eq!(back.triangle(t), m.triangle(t));
        }
        Ok(())
    });
}
