//! A fuzz campaign over the simulator's inputs: mutated scene TOML, generated scene parts and
//! generated ROS map bundles (YAML + a small PGM or PNG). Whatever the input, loading never
//! panics and gives a scene or one of the typed errors; every scene that loads is valid all
//! the way down (finite, within the documented limits) and round-trips through its TOML.
//!
//! About 72 000 cases in all (the counts are per test below); a few seconds in
//! `cargo test --release`.

mod common;

use ibsr_sim::scene::{
    MAX_ANGLE_DEG, MAX_BOUNDARY_THICKNESS, MAX_EXTENT, MAX_OBSTACLE_COORDINATE, MIN_LENGTH,
};
use ibsr_sim::{Goal, Obstacle, Pose, RosMapOptions, Scene, SceneParts, SimError, Start};
use proptest::prelude::*;
use proptest::sample::{Index, select};

/// proptest's settings here: `cases` cases, no regression files written into the tree.
fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// The checks every loaded scene passes, written from the documented limits.
fn assert_valid_and_round_trips(scene: &Scene) {
    let p = scene.to_parts();
    for v in [p.width, p.height, p.cell_size] {
        assert!(v.is_finite() && v > 0.0 && v <= MAX_EXTENT, "{p:?}");
    }
    assert!((0.0..=MAX_BOUNDARY_THICKNESS).contains(&p.boundary_thickness));
    assert!(p.start.heading_deg.abs() <= MAX_ANGLE_DEG);
    for o in &p.obstacles {
        assert!(o.angle_deg.abs() <= MAX_ANGLE_DEG);
        assert!(o.center.iter().all(|c| c.abs() <= MAX_OBSTACLE_COORDINATE));
        assert!(
            o.size
                .iter()
                .all(|s| (MIN_LENGTH..=MAX_OBSTACLE_COORDINATE).contains(s))
        );
    }
    let again = Scene::from_toml_str(&scene.to_toml(), "round trip").expect("round trip");
    assert_eq!(&again, scene);
}

/// An error of loading is one of the typed ones, names its origin and is one line.
fn assert_typed(e: &SimError, origin: &str) {
    assert!(
        matches!(
            e,
            SimError::Syntax { .. }
                | SimError::InvalidField { .. }
                | SimError::Map { .. }
                | SimError::Io { .. }
        ),
        "{e:?}"
    );
    let message = e.to_string();
    assert!(message.contains(origin), "{message}");
    assert_eq!(message.lines().count(), 1, "{message}");
}

/// Fragments a hostile or careless edit inserts into a TOML scene.
const TOML_TOKENS: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "1e39",
    "-1e39",
    "1e308",
    "-1",
    "0",
    "0.0",
    "5e-324",
    "[",
    "]",
    "{",
    "}",
    "=",
    "\"",
    "'",
    "#",
    ",",
    "\n",
    " ",
    "[[obstacles]]",
    "[start]",
    "[goal]",
    "center = [1.0, 2.0, 3.0]",
    "size = [0.1]",
    "x = 1e39",
    "heading_deg = 1e300",
    "boundary_thickness = 1e30",
    "cell_size = 1e308",
    "enclosed = false",
    "width = 4.0",
    "radius = 0.0",
    "angle_deg = nan",
    "\u{0}",
    "é",
    "name = \"x\"",
];

/// One edit of a text: (kind, where, what).
type Edit = (u8, Index, &'static str);

/// The byte range of the line of `bytes` that holds offset `i`, its newline included.
fn line_at(bytes: &[u8], i: usize) -> std::ops::Range<usize> {
    let start = bytes[..i]
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |k| k + 1);
    let end = bytes[i..]
        .iter()
        .position(|&b| b == b'\n')
        .map_or(bytes.len(), |k| i + k + 1);
    start..end
}

fn apply(text: &str, edits: &[Edit]) -> String {
    let mut bytes = text.as_bytes().to_vec();
    for (kind, at, token) in edits {
        let i = at.index(bytes.len() + 1);
        match kind % 5 {
            0 => bytes.splice(i..i, token.bytes()).for_each(drop), // insert
            1 => bytes.truncate(i),                                // truncate
            2 => {
                // replace the byte there
                if i < bytes.len() {
                    bytes[i] = token.as_bytes().first().copied().unwrap_or(b' ');
                }
            }
            3 => {
                // delete the line there
                bytes.drain(line_at(&bytes, i));
            }
            _ => {
                // duplicate the line there
                let line = line_at(&bytes, i);
                let (end, copy) = (line.end, bytes[line].to_vec());
                bytes.splice(end..end, copy).for_each(drop);
            }
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    prop::collection::vec((any::<u8>(), any::<Index>(), select(TOML_TOKENS)), 1..5)
}

proptest! {
    #![proptest_config(config(30_000))]

    #[test]
    fn mutated_scene_toml_loads_or_is_a_typed_error(
        which in 0usize..2,
        edits in edits(),
    ) {
        let base = Scene::builtin_toml(["maze4x4", "scatter6x6"][which]).unwrap();
        let text = apply(base, &edits);
        match Scene::from_toml_str(&text, "fuzz.toml") {
            Ok(scene) => assert_valid_and_round_trips(&scene),
            Err(e) => assert_typed(&e, "fuzz.toml"),
        }
    }
}

/// Extreme values a generated field sometimes takes instead of an ordinary one: those no
/// field accepts, and values at and around the documented limits.
const LIMITS: &[f64] = &[
    0.0,
    -0.0,
    5e-324,
    1e-7,
    -1.0,
    3600.0,
    3600.1,
    100.0,
    100.1,
    1e6,
    1e4,
    1e4 + 1.0,
];

/// A number, mostly in `[lo, hi)`, about one time in thirteen an extreme one.
fn number(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    prop_oneof![
        12 => lo..hi,
        1 => select(&common::NEVER_VALID[..]),
        1 => select(LIMITS),
    ]
}

fn obstacle() -> impl Strategy<Value = Obstacle> {
    (
        number(0.0, 10.0),
        number(0.0, 10.0),
        number(0.01, 2.0),
        number(0.01, 2.0),
        number(-180.0, 180.0),
    )
        .prop_map(|(x, y, w, h, angle_deg)| Obstacle {
            center: [x, y],
            size: [w, h],
            angle_deg,
        })
}

fn scene_parts() -> impl Strategy<Value = SceneParts> {
    (
        (
            number(2.0, 10.0),
            number(2.0, 10.0),
            number(0.2, 1.0),
            any::<bool>(),
            number(0.01, 0.5),
        ),
        (number(0.5, 1.5), number(0.5, 1.5), number(-360.0, 360.0)),
        (number(1.0, 10.0), number(1.0, 10.0), number(0.1, 1.0)),
        prop::collection::vec(obstacle(), 0..6),
    )
        .prop_map(
            |((w, h, c, enclosed, t), (sx, sy, sh), (gx, gy, gr), obstacles)| SceneParts {
                name: "generated".into(),
                description: String::new(),
                width: w,
                height: h,
                cell_size: c,
                enclosed,
                boundary_thickness: t,
                start: Start {
                    x: sx,
                    y: sy,
                    heading_deg: sh,
                },
                goal: Goal {
                    x: gx,
                    y: gy,
                    radius: gr,
                },
                obstacles,
                movers: Vec::new(),
            },
        )
}

proptest! {
    #![proptest_config(config(25_000))]

    #[test]
    fn generated_scene_parts_are_valid_or_a_named_field_error(parts in scene_parts()) {
        match Scene::new(parts, "generated") {
            Ok(scene) => assert_valid_and_round_trips(&scene),
            Err(e) => {
                assert!(matches!(e, SimError::InvalidField { .. }), "{e:?}");
                assert_typed(&e, "generated");
            }
        }
    }
}

/// A small map image: its format, size, header maximum, pixel bytes (cycled, or — when
/// `sparse` — every 23rd pixel, free ground elsewhere) and tail edit.
#[derive(Debug, Clone)]
struct MapImage {
    sparse: bool,
    format: u8,
    width: u32,
    height: u32,
    max: u32,
    pixels: Vec<u8>,
    tail: u8,
}

fn map_image() -> impl Strategy<Value = MapImage> {
    (
        any::<bool>(),
        0u8..4,
        prop_oneof![4 => 12u32..40, 1 => 1u32..12],
        prop_oneof![4 => 12u32..40, 1 => 1u32..12],
        select(&[255u32, 255, 255, 255, 255, 1, 0, 256, 65535, 70000][..]),
        prop::collection::vec(select(&[0u8, 0, 254, 254, 205, 100, 255, 1][..]), 0..64),
        0u8..12,
    )
        .prop_map(
            |(sparse, format, width, height, max, pixels, tail)| MapImage {
                sparse,
                format,
                width,
                height,
                max,
                pixels,
                tail,
            },
        )
}

/// The image's bytes: PGM P5, P2, PPM P6 or an 8-bit grey PNG; the pixel list is cycled
/// to the image's size (or, for some tails, cut short or extended).
fn encode(m: &MapImage) -> Vec<u8> {
    let n = (m.width * m.height) as usize;
    let channels = if m.format == 2 { 3 } else { 1 };
    let wide = m.max > 255 && m.format != 3;
    let sample = |k: usize| match m.sparse {
        true if !k.is_multiple_of(23) => 254,
        _ => m
            .pixels
            .get(k % m.pixels.len().max(1))
            .copied()
            .unwrap_or(254),
    };
    let count = match m.tail {
        0 => n * channels - 1, // one sample short
        _ => n * channels,
    };
    let mut out = match m.format {
        0 | 2 => {
            let magic = if m.format == 0 { "P5" } else { "P6" };
            let mut b =
                format!("{magic}\n# fuzz\n{} {}\n{}\n", m.width, m.height, m.max).into_bytes();
            for k in 0..count {
                if wide {
                    b.push(0);
                }
                b.push(sample(k));
            }
            b
        }
        1 => {
            let mut s = format!("P2 {} {} {}\n", m.width, m.height, m.max);
            for k in 0..count {
                s.push_str(&format!("{} ", sample(k)));
            }
            s.into_bytes()
        }
        _ => {
            let data: Vec<u8> = (0..n).map(sample).collect();
            let mut b = Vec::new();
            let mut enc = png::Encoder::new(&mut b, m.width, m.height);
            enc.set_color(png::ColorType::Grayscale);
            enc.set_depth(png::BitDepth::Eight);
            enc.write_header().unwrap().write_image_data(&data).unwrap();
            if m.tail == 0 {
                b.truncate(b.len() / 2);
            }
            b
        }
    };
    match m.tail {
        1 => out.extend(b"\n"),
        2 => out.extend([7u8, 7, 7]),
        3 => out.truncate(out.len() / 3),
        _ => {}
    }
    out
}

/// Values of the YAML keys: ordinary ones and hostile ones.
const YAML_VALUES: &[&str] = &[
    "0.1",
    "0.05",
    "0.5",
    "0",
    "-0.1",
    "1e39",
    "1e-300",
    ".nan",
    ".inf",
    "fast",
    "[0, 0, 0]",
    "[0.0, 0.0, 0.0]",
    "[-0.5, -0.5, 0]",
    "[1e308, 0, 0]",
    "[0, 0]",
    "[0, 0, 0.5]",
    "{}",
    "~",
    "0.65",
    "0.196",
    "1",
    "2",
    "true",
    "trinary",
    "scale",
    "raw",
    "\"m #2.img\"",
    "m #2.img",
];

const YAML_KEYS: &[&str] = &[
    "image",
    "resolution",
    "origin",
    "negate",
    "occupied_thresh",
    "free_thresh",
    "mode",
    "colour",
];

/// A map YAML: the three required keys (mostly sensible), then, three times in ten, one or
/// two more lines of any key and value.
fn map_yaml() -> impl Strategy<Value = String> {
    (
        prop::option::weighted(0.95, select(&["0.1", "0.1", "0.2", "0.05"][..])),
        prop::option::weighted(0.95, select(&["[0, 0, 0]", "[-0.4, 0.3, 0]"][..])),
        prop::option::weighted(
            0.3,
            prop::collection::vec((select(YAML_KEYS), select(YAML_VALUES)), 1..3),
        ),
        prop::bool::weighted(0.9),
    )
        .prop_map(|(resolution, origin, extra, image_first)| {
            let mut lines = Vec::new();
            if image_first {
                lines.push("image: m.img".to_string());
            }
            if let Some(r) = resolution {
                lines.push(format!("resolution: {r}"));
            }
            if let Some(o) = origin {
                lines.push(format!("origin: {o}"));
            }
            lines.extend(extra.iter().flatten().map(|(k, v)| format!("{k}: {v}")));
            lines.join("\n") + "\n"
        })
}

fn map_options() -> impl Strategy<Value = RosMapOptions> {
    (
        (number(0.3, 1.2), number(0.3, 1.2), number(-7.0, 7.0)),
        (number(0.3, 4.0), number(0.3, 4.0), number(0.1, 1.0)),
        number(0.1, 1.0),
        any::<bool>(),
    )
        .prop_map(
            |((sx, sy, st), (gx, gy, gr), cell_size, unknown_is_occupied)| RosMapOptions {
                name: "fuzz_map".into(),
                start: Pose::new(sx, sy, st),
                goal: [gx, gy],
                goal_radius: gr,
                cell_size,
                unknown_is_occupied,
            },
        )
}

proptest! {
    #![proptest_config(config(17_000))]

    #[test]
    fn generated_ros_map_bundles_load_or_are_a_typed_error(
        yaml in map_yaml(),
        image in map_image(),
        options in map_options(),
    ) {
        // One directory per thread, rewritten by every case (cases run one after another),
        // in memory where the system has a tmpfs: the campaign measures the readers, not the
        // disk.
        thread_local! {
            static DIR: common::TempDir = common::TempDir::in_memory("fuzz_maps");
        }
        DIR.with(|dir| {
            let yaml_path = dir.join("m.yaml");
            std::fs::write(&yaml_path, &yaml).unwrap();
            std::fs::write(dir.join("m.img"), encode(&image)).unwrap();
            if yaml.contains("#2") {
                std::fs::write(dir.join("m #2.img"), encode(&image)).unwrap();
            }
            match Scene::from_ros_map(&yaml_path, &options) {
                Ok(scene) => assert_valid_and_round_trips(&scene),
                Err(e) => assert_typed(&e, "fuzz_maps"),
            }
        });
    }
}
