//! Pictures of runs: frames read back as written, a rendered frame with its particles
//! where the camera puts them, `thinwall render` and a run's preview, and the refusals
//! of bad input by name.

use std::path::{Path, PathBuf};

use render::{Image, RenderOptions, Renderer};
use rstest::rstest;
use scene::frames::{FrameFormat, write_frame};
use scene::readback::{Frame, frame_files, read_frame, read_poses};
use scene::run::{Flow, RunOptions};
use scene::spec::LoadedScene;
use sph_core::{Point, Vector};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("thinwall-render-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn tool(args: &[&str]) -> anyhow::Result<thinwall::Outcome> {
    thinwall::run(std::iter::once("thinwall").chain(args.iter().copied()))
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `n` particles with values a single-precision file stores exactly, so that a frame
/// read back equals the one written.
fn frame(n: usize) -> Frame {
    let f = |i: usize| i as f64;
    Frame {
        time: 0.375,
        positions: (0..n)
            .map(|i| Point::new(0.25 * f(i), -0.5, 1.0 + f(i)))
            .collect(),
        velocities: (0..n).map(|i| Vector::new(f(i), 2.0, -0.125 * f(i))).collect(),
        densities: (0..n).map(|i| 1000.0 + f(i)).collect(),
        ids: (0..n).map(|i| 7 + 3 * i as u32).collect(),
    }
}

#[rstest]
#[case::vtk(FrameFormat::Vtk, 5)]
#[case::ply(FrameFormat::Ply, 5)]
#[case::vtk_empty(FrameFormat::Vtk, 0)]
#[case::ply_empty(FrameFormat::Ply, 0)]
fn a_frame_reads_back_as_it_was_written(#[case] format: FrameFormat, #[case] n: usize) {
    let d = scratch(&format!("roundtrip-{}-{n}", format.extension()));
    let written = frame(n);
    let paths = write_frame(&d, 0, &written.data(), &[format]).unwrap();
    assert_eq!(read_frame(&paths[0]).unwrap(), written);
    assert_eq!(frame_files(&d).unwrap(), paths);
}

#[test]
fn values_read_back_to_single_precision() {
    let d = scratch("precision");
    let mut written = frame(3);
    written.time = 0.1;
    written.positions[1] = Point::new(0.1, 1.0 / 3.0, -2.7);
    written.velocities[2] = Vector::new(1e-3, -7.77, 1.0 / 7.0);
    let paths = write_frame(&d, 0, &written.data(), &[FrameFormat::Vtk, FrameFormat::Ply]).unwrap();
    for p in &paths {
        let read = read_frame(p).unwrap();
        // The time is written with 13 significant digits, the rest in single precision.
        assert!((read.time - 0.1).abs() < 1e-13, "{}", read.time);
        let single = |x: f64| x as f32 as f64;
        assert_eq!(read.positions[1], written.positions[1].map(single));
        assert_eq!(read.velocities[2], written.velocities[2].map(single));
        assert_eq!(read.ids, written.ids);
    }
}

#[test]
fn a_run_lists_its_frames_by_index_preferring_vtk() {
    let d = scratch("listing");
    let f = frame(2);
    write_frame(&d, 0, &f.data(), &[FrameFormat::Ply]).unwrap();
    write_frame(&d, 1, &f.data(), &[FrameFormat::Vtk, FrameFormat::Ply]).unwrap();
    std::fs::write(d.join("frame_00001.vtk.tmp4"), "partial").unwrap();
    let files = frame_files(&d).unwrap();
    assert_eq!(files, [d.join("frame_00000.ply"), d.join("frame_00001.vtk")]);
    write_frame(&d, 3, &f.data(), &[FrameFormat::Vtk]).unwrap();
    let e = frame_files(&d).unwrap_err().to_string();
    assert!(
        e.contains("frame 2 is missing") && e.contains("frame_00003.vtk"),
        "{e}"
    );
}

#[rstest]
#[case::vtk(FrameFormat::Vtk)]
#[case::ply(FrameFormat::Ply)]
fn a_truncated_frame_is_refused_by_name(#[case] format: FrameFormat) {
    let d = scratch(&format!("truncated-{}", format.extension()));
    let paths = write_frame(&d, 0, &frame(40).data(), &[format]).unwrap();
    let bytes = std::fs::read(&paths[0]).unwrap();
    std::fs::write(&paths[0], &bytes[..bytes.len() * 2 / 3]).unwrap();
    let e = read_frame(&paths[0]).unwrap_err().to_string();
    assert!(e.contains(path(&paths[0])) && e.contains("truncated"), "{e}");
}

#[rstest]
#[case::vtk(FrameFormat::Vtk)]
#[case::ply(FrameFormat::Ply)]
fn a_frame_with_a_nan_is_refused_naming_the_particle(#[case] format: FrameFormat) {
    let d = scratch(&format!("nan-{}", format.extension()));
    let mut f = frame(4);
    f.velocities[2].y = f64::NAN;
    let paths = write_frame(&d, 0, &f.data(), &[format]).unwrap();
    let e = read_frame(&paths[0]).unwrap_err().to_string();
    assert!(
        e.contains(path(&paths[0])) && e.contains("particle 2 (id 13) has a velocity that is not finite"),
        "{e}"
    );
}

#[test]
fn a_frame_whose_counts_disagree_is_refused() {
    use vtkio::model::{
        Attribute, Attributes, ByteOrder, DataSet, FieldArray, PolyDataPiece, Version, VertexNumbers, Vtk,
    };
    let d = scratch("counts");
    let file = d.join("frame_00000.vtk");
    let vtk = Vtk {
        version: Version::new_legacy(4, 2),
        title: "thinwall frame 00000, t = 0.0e0 s".into(),
        byte_order: ByteOrder::BigEndian,
        file_path: None,
        data: DataSet::inline(PolyDataPiece {
            points: vec![0.0f32; 6].into(),
            verts: Some(VertexNumbers::Legacy {
                num_cells: 2,
                vertices: vec![1, 0, 1, 1],
            }),
            data: Attributes {
                point: vec![
                    Attribute::vectors("velocity").with_data(vec![0.0f32; 6]),
                    Attribute::scalars("density", 1).with_data(vec![1000.0f32; 2]),
                    // One id for two points: the legacy format gives a field array its
                    // own count, so the reader sees the disagreement.
                    Attribute::field("FieldData").add_field_data(FieldArray {
                        name: "id".to_string(),
                        elem: 1,
                        data: vec![7u32].into(),
                    }),
                ],
                cell: Vec::new(),
            },
            ..Default::default()
        }),
    };
    let mut bytes = Vec::new();
    vtk.write_legacy(&mut bytes).unwrap();
    std::fs::write(&file, bytes).unwrap();
    let e = read_frame(&file).unwrap_err().to_string();
    assert!(e.contains(path(&file)) && e.contains("1 ids for 2 points"), "{e}");
    std::fs::write(d.join("frame_00001.csv"), "x,y,z").unwrap();
    let e = read_frame(&d.join("frame_00001.csv")).unwrap_err().to_string();
    assert!(e.contains("not a frame file"), "{e}");
}

#[test]
fn a_malformed_pose_is_refused_at_its_line() {
    let d = scratch("poses");
    let file = d.join("bodies.jsonl");
    let good = r#"{"frame":0,"time":0.0,"body":"paddle","translation":[0,0,0],"rotation":[1,0,0,0]}"#;
    for (second, expected) in [
        (r#"{"frame":1,"time":0.1,"body":"paddle""#, "bodies.jsonl:2:"),
        (
            r#"{"frame":1,"time":0.1,"body":"paddle","translation":[0,0],"rotation":[1,0,0,0]}"#,
            "translation",
        ),
        (
            r#"{"frame":1,"time":0.1,"body":"paddle","translation":[0,0,0],"rotation":[2,0,0,0]}"#,
            "bodies.jsonl:2: the rotation of `paddle` is not a unit quaternion",
        ),
    ] {
        std::fs::write(&file, format!("{good}\n{second}\n")).unwrap();
        let e = read_poses(&file).unwrap_err().to_string();
        assert!(e.contains(expected), "{expected:?} not in {e}");
    }
    std::fs::write(&file, format!("{good}\n")).unwrap();
    assert_eq!(read_poses(&file).unwrap().len(), 1);
}

/// A block of fluid resting on a membrane at y = 0.2 m, and a still floor box below it.
const ON_A_MEMBRANE: &str = r#"{
  "solver": {"name": "dfsph"},
  "spacing": 0.025,
  "time_step": {"fixed": 0.005},
  "duration": 0.1,
  "domain": {"min": [-0.3, -0.1, -0.3], "max": [0.3, 0.6, 0.3]},
  "fluid": [{"min": [-0.1, 0.22, -0.1], "max": [0.1, 0.35, 0.1]}],
  "bodies": [{"name": "membrane", "shape": {"kind": "box", "min": [-0.25, 0.2, -0.25], "max": [0.25, 0.2, 0.25]},
              "shell": true, "thickness": 0.01, "cell_size": 0.01, "restitution": 0.0}],
  "output": {"frame_rate": 20, "formats": ["vtk"], "checkpoint": false}
}"#;

fn membrane_run(name: &str, text: &str) -> PathBuf {
    let dir = scratch(name).join("run");
    let scene = LoadedScene::from_text(text.to_string(), Path::new("membrane.json"), Path::new(".")).unwrap();
    scene::run::run(&scene, &dir, RunOptions::default(), &mut |_| Flow::Continue).unwrap();
    dir
}

/// Whether a pixel is a particle's: saturated, where the background, the bodies and the
/// text are greys.
fn is_particle(px: [u8; 4]) -> bool {
    let (max, min) = (px[..3].iter().max().unwrap(), px[..3].iter().min().unwrap());
    max - min > 40
}

#[rstest]
#[case::front("azimuth=0:elevation=0:target=0,0.2,0", 400, 300)]
#[case::side("azimuth=90:elevation=0:target=0,0.2,0:fov=50", 320, 320)]
#[case::back("azimuth=200:elevation=0:target=0,0.2,0:distance=1.5", 500, 280)]
fn the_fluid_on_a_membrane_is_drawn_above_its_line(#[case] camera: &str, #[case] w: u32, #[case] h: u32) {
    let dir = membrane_run(&format!("above-{w}"), ON_A_MEMBRANE);
    let options = RenderOptions::default()
        .with_camera(camera.parse().unwrap())
        .with_size(w, h);
    let renderer = Renderer::open(&dir, &options).unwrap();
    assert_eq!(renderer.frames(), 3);
    let last = renderer.frames() - 1;
    let image: Image = renderer.draw(last).unwrap();
    assert_eq!(
        (image.width, image.height, image.rgba.len()),
        (w, h, (4 * w * h) as usize)
    );
    // With the eye in the membrane's plane, the membrane is the image's middle row.
    let cam = renderer.camera();
    let line = cam.project(&Point::new(0.1, 0.2, -0.1)).unwrap().y;
    assert!((line - h as f64 / 2.0).abs() < 1e-6, "{line}");
    // The legend's bar is coloured too: rows under it are left out.
    let rows = h - 40;
    let (mut above, mut below, mut sum_x) = (0u64, 0u64, 0.0);
    for y in 0..rows {
        for x in 0..w {
            if is_particle(image.pixel(x, y)) {
                let centre = y as f64 + 0.5;
                if centre < line {
                    above += 1;
                    sum_x += x as f64 + 0.5;
                } else if centre > line + 3.0 {
                    below += 1;
                }
            }
        }
    }
    assert!(above > 200, "{above} particle pixels above the membrane");
    assert_eq!(
        below, 0,
        "{below} particle pixels below the membrane ({above} above)"
    );
    // The block is centred on the axis every camera here looks along.
    let mean_x = sum_x / above as f64;
    assert!((mean_x - w as f64 / 2.0).abs() < 0.1 * w as f64, "{mean_x}");
}

#[test]
fn a_particle_lands_where_the_camera_projects_it() {
    let dir = membrane_run("one-particle", ON_A_MEMBRANE);
    // One particle, off-centre, in place of the run's first frame.
    let mut f = frame(1);
    f.positions[0] = Point::new(0.15, 0.45, 0.05);
    f.velocities[0] = Vector::new(0.0, -1.0, 0.0);
    write_frame(&dir, 0, &f.data(), &[FrameFormat::Vtk]).unwrap();
    let options = RenderOptions::default().with_size(480, 360).with_max_speed(2.0);
    let renderer = Renderer::open(&dir, &options).unwrap();
    let image = renderer.draw(0).unwrap();
    let q = renderer.camera().project(&f.positions[0]).unwrap();
    let (mut n, mut sx, mut sy) = (0.0, 0.0, 0.0);
    for y in 0..image.height {
        for x in 0..image.width {
            if is_particle(image.pixel(x, y)) && y < image.height - 40 {
                n += 1.0;
                sx += x as f64 + 0.5;
                sy += y as f64 + 0.5;
            }
        }
    }
    let radius = 0.5 * 0.025 * renderer.camera().scale_at(q.depth);
    assert!(
        n > 0.5 * std::f64::consts::PI * radius * radius,
        "{n} pixels for a radius of {radius}"
    );
    assert!(
        (sx / n - q.x).abs() < 1.0 && (sy / n - q.y).abs() < 1.0,
        "{} {} against {q:?}",
        sx / n,
        sy / n
    );
}

fn png_size(file: &Path) -> (u32, u32) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(file).unwrap()));
    let reader = decoder.read_info().unwrap();
    (reader.info().width, reader.info().height)
}

fn gif_frames(file: &Path) -> (u16, u16, usize) {
    let mut decoder = gif::DecodeOptions::new()
        .read_info(std::fs::File::open(file).unwrap())
        .unwrap();
    let (w, h) = (decoder.width(), decoder.height());
    let mut n = 0;
    while decoder.read_next_frame().unwrap().is_some() {
        n += 1;
    }
    (w, h, n)
}

#[test]
fn thinwall_render_writes_every_frame_and_a_preview() {
    let dir = membrane_run("cli", ON_A_MEMBRANE);
    let out = dir.join("render");
    // An earlier render of a longer run left an image past the last frame.
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("frame_0007.png"), "stale").unwrap();
    tool(&[
        "render",
        path(&dir),
        "--size",
        "320x200",
        "--preview-size",
        "160x100",
    ])
    .unwrap();
    let images: Vec<_> = (0..3).map(|i| out.join(render::image_file_name(i))).collect();
    for image in &images {
        assert_eq!(png_size(image), (320, 200), "{}", image.display());
    }
    assert!(!out.join("frame_0007.png").exists());
    assert_eq!(gif_frames(&out.join("preview.gif")), (160, 100, 3));
    let elsewhere = dir.parent().unwrap().join("pictures");
    tool(&["render", path(&dir), "--preview-only", "--out", path(&elsewhere)]).unwrap();
    assert_eq!(gif_frames(&elsewhere.join("preview.gif")), (400, 300, 3));
    assert!(!elsewhere.join("frame_0000.png").exists());
}

#[rstest]
#[case::missing_dir(&["render", "NOWHERE"], "no such directory")]
#[case::bad_camera(&["render", "DIR", "--camera", "azimuth=30:zoom=2"], "--camera")]
#[case::bad_camera_key(&["render", "DIR", "--camera", "azimuth=30:zoom=2"], "unknown key `zoom`")]
#[case::bad_size(&["render", "DIR", "--size", "800by600"], "is not `WIDTHxHEIGHT`")]
#[case::tiny_size(&["render", "DIR", "--size", "8x600"], "each side must be from 16")]
#[case::bad_speed(&["render", "DIR", "--max-speed", "0"], "max speed: 0 m/s")]
fn thinwall_render_refuses_bad_input_by_name(#[case] args: &[&str], #[case] expected: &str) {
    let base = scratch(&format!("refuse-{}", expected.len()));
    let dir = base.join("run");
    std::fs::create_dir_all(&dir).unwrap();
    let missing = base.join("missing");
    let args: Vec<&str> = args
        .iter()
        .map(|a| match *a {
            "DIR" => path(&dir),
            "NOWHERE" => path(&missing),
            other => other,
        })
        .collect();
    let e = format!("{:#}", tool(&args).unwrap_err());
    assert!(e.contains(expected), "{expected:?} not in {e}");
    if args[1] == path(&missing) {
        assert!(e.contains(path(&missing)), "{e}");
    }
}

#[test]
fn a_run_without_its_poses_or_frames_is_refused_by_name() {
    let base = scratch("incomplete");
    let dir = base.join("run");
    std::fs::create_dir_all(&dir).unwrap();
    let e = format!("{:#}", tool(&["render", path(&dir)]).unwrap_err());
    assert!(e.contains("scene.json"), "{e}");
    // A sliding cube: its poses are in bodies.jsonl, which is then cut short.
    let moving = ON_A_MEMBRANE.replace(
        r#""restitution": 0.0}]"#,
        r#""restitution": 0.0},
             {"name": "slider", "shape": {"kind": "box", "min": [-0.25, 0.0, -0.05], "max": [-0.15, 0.1, 0.05]},
              "cell_size": 0.025, "motion": {"constant": {"linear_velocity": [1, 0, 0], "angular_velocity": [0, 0, 0], "center": [0, 0, 0]}}}]"#,
    );
    let dir = membrane_run("incomplete-moving", &moving);
    let poses = dir.join("bodies.jsonl");
    assert_eq!(read_poses(&poses).unwrap().len(), 3);
    let text = std::fs::read_to_string(&poses).unwrap();
    std::fs::write(&poses, text.lines().take(2).collect::<Vec<_>>().join("\n")).unwrap();
    let e = format!("{:#}", tool(&["render", path(&dir)]).unwrap_err());
    assert!(
        e.contains("bodies.jsonl: no pose of moving body `slider` at frame 2"),
        "{e}"
    );
    std::fs::write(&poses, "{\"frame\": 0,\n").unwrap();
    let e = format!("{:#}", tool(&["render", path(&dir)]).unwrap_err());
    assert!(e.contains("bodies.jsonl:1:"), "{e}");
}

#[test]
fn a_moving_body_is_drawn_where_its_pose_puts_it() {
    // A large cube sliding along x across the view: the grey it covers moves with it.
    let moving = ON_A_MEMBRANE.replace(
        r#""restitution": 0.0}]"#,
        r#""restitution": 0.0},
             {"name": "slider", "shape": {"kind": "box", "min": [-0.25, 0.4, -0.05], "max": [-0.15, 0.5, 0.05]},
              "cell_size": 0.025, "motion": {"constant": {"linear_velocity": [3, 0, 0], "angular_velocity": [0, 0, 0], "center": [0, 0, 0]}}}]"#,
    );
    let dir = membrane_run("moving-drawn", &moving);
    let options = RenderOptions::default()
        .with_camera("azimuth=0:elevation=0".parse().unwrap())
        .with_size(400, 300);
    let renderer = Renderer::open(&dir, &options).unwrap();
    let grey_x = |image: &Image| {
        let (mut n, mut sx) = (0.0, 0.0);
        for y in 40..image.height - 40 {
            for x in 0..image.width {
                let px = image.pixel(x, y);
                if !is_particle(px) && px[..3] != render::BACKGROUND {
                    n += 1.0;
                    sx += x as f64;
                }
            }
        }
        sx / n
    };
    let cam = *renderer.camera();
    let x0 = grey_x(&renderer.draw(0).unwrap());
    let x2 = grey_x(&renderer.draw(2).unwrap());
    // The cube moves 0.3 m in 0.1 s; the membrane's grey stays, so the shift is smaller.
    let shift = cam.project(&Point::new(0.1, 0.45, 0.0)).unwrap().x
        - cam.project(&Point::new(-0.2, 0.45, 0.0)).unwrap().x;
    assert!(
        x2 - x0 > 0.1 * shift && x2 - x0 < shift,
        "{x0} -> {x2}, cube shift {shift}"
    );
}

#[test]
fn a_run_asking_for_a_preview_writes_one_and_a_bad_camera_stops_it_first() {
    let base = scratch("run-preview");
    let text = ON_A_MEMBRANE.replace(
        r#""checkpoint": false}"#,
        r#""checkpoint": false, "preview": {"size": [200, 150], "frames": true}}"#,
    );
    let scene = base.join("scene.json");
    std::fs::write(&scene, &text).unwrap();
    let dir = base.join("run");
    tool(&["run", path(&scene), "--out", path(&dir), "--quiet"]).unwrap();
    assert_eq!(gif_frames(&dir.join("render/preview.gif")), (200, 150, 3));
    assert_eq!(png_size(&dir.join("render/frame_0002.png")), (800, 600));

    let bad = text.replace(r#""frames": true"#, r#""camera": "elevation=95""#);
    std::fs::write(&scene, bad).unwrap();
    let fresh = base.join("never");
    let e = format!(
        "{:#}",
        tool(&["run", path(&scene), "--out", path(&fresh), "--quiet"]).unwrap_err()
    );
    assert!(
        e.contains("scene.json: field `output.preview.camera`") && e.contains("below 90"),
        "{e}"
    );
    assert!(!fresh.exists(), "the run did not start");
}
