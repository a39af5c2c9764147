//! Files that are not what they claim: non-regular files are refused without blocking,
//! errors show none of a foreign file's content, and lenient readings (extra array
//! elements, duplicate keys, a `#` in an image name, data after the last pixel) are named
//! errors. Map `image:` paths follow ROS map_server (relative to the YAML, absolute allowed).

mod common;

use std::path::Path;
use std::time::{Duration, Instant};

use common::TempDir;
use ibsr_sim::{Pose, RosMapOptions, Scene, SimError};

/// A line no error message may repeat.
const SECRET: &str = "SECRET_token_4f9a";

fn options() -> RosMapOptions {
    RosMapOptions::new(Pose::new(0.5, 0.5, 0.0), [1.5, 1.5])
}

/// A 20 x 20 all-free binary PGM at `path`.
fn write_free_pgm(path: &Path) {
    let mut pgm = b"P5 20 20 255\n".to_vec();
    pgm.extend([254u8; 400]);
    std::fs::write(path, pgm).unwrap();
}

fn write_yaml(path: &Path, image: &str) {
    std::fs::write(
        path,
        format!("image: {image}\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\n"),
    )
    .unwrap();
}

/// Runs `f` on another thread and fails the test if it has not returned within 10 s (a
/// read that blocks on a FIFO or reads /dev/zero forever).
fn within_seconds<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || tx.send(f()));
    rx.recv_timeout(Duration::from_secs(10))
        .expect("the read blocked")
}

fn assert_io_error<T: std::fmt::Debug>(result: Result<T, SimError>, origin: &Path) {
    match result {
        Err(SimError::Io { origin: o, message }) => {
            assert_eq!(o, origin.display().to_string());
            assert!(message.contains("not a regular file"), "{message}");
        }
        other => panic!("expected an I/O error, got {other:?}"),
    }
}

#[cfg(unix)]
#[test]
fn fifos_devices_and_directories_are_refused_at_once() {
    let dir = TempDir::new("files_fifo");
    let fifo = dir.join("scene.toml");
    assert!(
        std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let started = Instant::now();
    for path in [fifo.clone(), "/dev/zero".into(), dir.0.clone()] {
        let p = path.clone();
        assert_io_error(within_seconds(move || Scene::load(&p)), &path);
        let p = path.clone();
        assert_io_error(
            within_seconds(move || Scene::from_ros_map(&p, &options())),
            &path,
        );
        // The image of a valid YAML file.
        let yaml = dir.join("map.yaml");
        write_yaml(&yaml, &path.display().to_string());
        assert_io_error(
            within_seconds(move || Scene::from_ros_map(&yaml, &options())),
            &path,
        );
    }
    assert!(started.elapsed() < Duration::from_secs(5));
}

fn message_of<T: std::fmt::Debug>(result: Result<T, SimError>) -> String {
    result.expect_err("expected an error").to_string()
}

#[test]
fn errors_show_no_content_of_a_foreign_file() {
    let dir = TempDir::new("files_foreign");
    let foreign: &[&str] = &[
        &format!("root:x:0:0:{SECRET}:/root:/bin/sh\n"),
        // Key names are the only words of a file a message repeats (`unknown field
        // `colour``): values never are.
        &format!("colour = \"{SECRET}\"\n"),
        &format!("name = \"{SECRET}\"\n[[[x\n"),
        &format!("width = \"{SECRET}\"\n"),
        &format!("P5 {SECRET} 1 255\n"),
        &format!("P2 2 1 255\n{SECRET} 0\n"),
        &format!("- {SECRET}\n- b\n"),
        &format!("image: [{SECRET}]\n"),
        &format!("image: m.pgm\nresolution: {SECRET}\norigin: [0, 0, 0]\n"),
        &format!("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nmode: \"{SECRET} x\"\n"),
        &format!("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: {SECRET}\n"),
    ];
    for (i, text) in foreign.iter().enumerate() {
        let path = dir.join(&format!("f{i}"));
        std::fs::write(&path, text).unwrap();
        for message in [
            message_of(Scene::load(&path)),
            message_of(Scene::from_ros_map(&path, &options())),
        ] {
            assert!(!message.contains("SECRET"), "{text:?} -> {message}");
            assert!(message.contains(&path.display().to_string()), "{message}");
        }
        // The same file as the image of a valid map YAML.
        let yaml = dir.join(&format!("y{i}.yaml"));
        write_yaml(&yaml, &format!("f{i}"));
        let message = message_of(Scene::from_ros_map(&yaml, &options()));
        assert!(!message.contains("SECRET"), "{text:?} -> {message}");
    }
}

#[test]
fn syntax_errors_give_line_column_and_key_names_only() {
    let maze = Scene::builtin_toml("maze4x4").unwrap();
    let text = maze.replacen(
        "width = 4.0",
        &format!("width = 4.0\ncolour = \"{SECRET}\""),
        1,
    );
    let line = text.lines().position(|l| l.starts_with("colour")).unwrap() + 1;
    let message = message_of(Scene::from_toml_str(&text, "s.toml"));
    assert!(
        message.contains(&format!("line {line} column 1")),
        "{message}"
    );
    assert!(
        message.contains("`colour`") && !message.contains("SECRET"),
        "{message}"
    );
    assert_eq!(message.lines().count(), 1, "{message}");
}

#[test]
fn extra_elements_of_a_pair_are_rejected() {
    let maze = Scene::builtin_toml("maze4x4").unwrap();
    let first_center = maze.lines().find(|l| l.starts_with("center")).unwrap();
    let longer = first_center.replace(']', ", 9.0]");
    let message = message_of(Scene::from_toml_str(
        &maze.replacen(first_center, &longer, 1),
        "s",
    ));
    assert!(
        message.contains("length 3") && message.contains("two numbers"),
        "{message}"
    );
    let shorter = "center = [1.0]";
    let message = message_of(Scene::from_toml_str(
        &maze.replacen(first_center, shorter, 1),
        "s",
    ));
    assert!(message.contains("length 1"), "{message}");
    // JSON (the Python binding's options) likewise.
    let json = r#"{"name": "m", "start": {"x": 0.5, "y": 0.5, "theta": 0.0},
        "goal": [1.5, 1.5, 0.0], "goal_radius": 0.5, "cell_size": 0.5,
        "unknown_is_occupied": true}"#;
    assert!(serde_json::from_str::<RosMapOptions>(json).is_err());
    let json = json.replace("[1.5, 1.5, 0.0]", "[1.5, 1.5]");
    assert!(serde_json::from_str::<RosMapOptions>(&json).is_ok());
}

#[test]
fn duplicate_yaml_keys_are_rejected() {
    let dir = TempDir::new("files_dup");
    write_free_pgm(&dir.join("m.pgm"));
    let yaml = dir.join("m.yaml");
    std::fs::write(
        &yaml,
        "image: m.pgm\nresolution: 0.1\nresolution: 0.2\norigin: [0, 0, 0]\n",
    )
    .unwrap();
    let message = message_of(Scene::from_ros_map(&yaml, &options()));
    assert!(
        message.contains("duplicate") && message.contains("resolution"),
        "{message}"
    );
}

#[test]
fn a_hash_in_an_image_name_is_kept_or_named() {
    let dir = TempDir::new("files_hash");
    write_free_pgm(&dir.join("map #2.pgm"));
    write_free_pgm(&dir.join("map"));
    write_free_pgm(&dir.join("a#b.pgm"));
    let yaml = dir.join("m.yaml");
    // Unquoted, YAML would read `map` and a comment: an error names the line.
    write_yaml(&yaml, "map #2.pgm");
    let e = Scene::from_ros_map(&yaml, &options()).unwrap_err();
    assert!(
        matches!(&e, SimError::Map { location, .. } if location == "line 1"),
        "{e}"
    );
    // Quoted, or without a blank before it, the `#` is part of the name.
    for name in ["\"map #2.pgm\"", "'map #2.pgm'", "a#b.pgm"] {
        write_yaml(&yaml, name);
        assert!(Scene::from_ros_map(&yaml, &options()).is_ok(), "{name}");
    }
    // A comment after a quoted name, or after a name without blanks, is a comment.
    write_yaml(&yaml, "\"map #2.pgm\" # the second map");
    assert!(Scene::from_ros_map(&yaml, &options()).is_ok());
}

#[test]
fn data_after_the_last_pixel_is_rejected() {
    let dir = TempDir::new("files_trailing");
    let yaml = dir.join("m.yaml");
    write_yaml(&yaml, "m.pgm");
    let mut pgm = b"P5 20 20 255\n".to_vec();
    pgm.extend([254u8; 400]);
    for (tail, ok) in [
        (&b""[..], true),
        (b"\n", true),
        (b"\x00", false),
        (b"P5 1 1 255\n\x00", false),
    ] {
        let mut bytes = pgm.clone();
        bytes.extend(tail);
        std::fs::write(dir.join("m.pgm"), &bytes).unwrap();
        let result = Scene::from_ros_map(&yaml, &options());
        assert_eq!(result.is_ok(), ok, "{tail:?}: {result:?}");
        if let Err(e) = result {
            assert!(
                matches!(&e, SimError::Map { location, .. } if location == "end of file"),
                "{e}"
            );
        }
    }
    let ascii = "P2 2 1 255\n254 254\n";
    std::fs::write(dir.join("m.pgm"), format!("{ascii}254\n")).unwrap();
    assert!(Scene::from_ros_map(&yaml, &options()).is_err());
}

#[test]
fn image_paths_are_relative_to_the_yaml_or_absolute() {
    let dir = TempDir::new("files_paths");
    std::fs::create_dir_all(dir.join("maps")).unwrap();
    write_free_pgm(&dir.join("maps/m.pgm"));
    let yaml = dir.join("maps/m.yaml");
    write_yaml(&yaml, "m.pgm"); // next to the YAML, whatever the working directory
    assert!(Scene::from_ros_map(&yaml, &options()).is_ok());
    write_yaml(&yaml, &dir.join("maps/m.pgm").display().to_string());
    assert!(Scene::from_ros_map(&yaml, &options()).is_ok());
    write_yaml(&yaml, "maps/m.pgm"); // not relative to the working directory or its parent
    assert!(matches!(
        Scene::from_ros_map(&yaml, &options()),
        Err(SimError::Io { .. })
    ));
}

#[test]
fn saves_leave_no_temporary_file_and_name_the_path() {
    let dir = TempDir::new("files_save");
    let scene = Scene::builtin("maze4x4").unwrap();
    let path = dir.join("s.toml");
    scene.save(&path).unwrap();
    scene.save(&path).unwrap();
    assert_eq!(Scene::load(&path).unwrap(), scene);
    let names: Vec<_> = std::fs::read_dir(&dir.0)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["s.toml"]);
    let e = scene.save(dir.join("no/such/dir/s.toml")).unwrap_err();
    assert!(e.to_string().contains("no/such/dir/s.toml"), "{e}");
}
