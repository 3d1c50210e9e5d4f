//! Users' own URDFs through `harness robot ... --urdf`: meshes, package roots and malformed files.

use std::path::Path;

use e2e::{harness, stderr, stdout};

fn write_stl(path: &Path) {
    // Binary STL, one triangle.
    let mut bytes = vec![0u8; 80];
    bytes.extend_from_slice(&1u32.to_le_bytes());
    bytes.extend_from_slice(&[0u8; 12]);
    for v in [[0.0f32, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]] {
        for c in v {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
    }
    bytes.extend_from_slice(&[0u8; 2]);
    std::fs::write(path, bytes).unwrap();
}

fn two_link_urdf(mesh: &str) -> String {
    format!(
        r#"<robot name="tiny">
  <link name="base"><collision><geometry><mesh filename="{mesh}"/></geometry></collision></link>
  <link name="tool"><collision><geometry><mesh filename="meshes/tool.obj"/></geometry></collision></link>
  <joint name="slide" type="prismatic"><parent link="base"/><child link="tool"/>
    <origin xyz="0 0 0.5"/><axis xyz="1 0 0"/><limit lower="0" upper="0.3" velocity="0.5" effort="50"/></joint>
</robot>"#
    )
}

fn setup() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("pkgs/tiny_description/meshes")).unwrap();
    std::fs::create_dir_all(dir.path().join("robot/meshes")).unwrap();
    write_stl(&dir.path().join("pkgs/tiny_description/meshes/base.stl"));
    std::fs::write(
        dir.path().join("robot/meshes/tool.obj"),
        "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("robot/tiny.urdf"),
        two_link_urdf("package://tiny_description/meshes/base.stl"),
    )
    .unwrap();
    dir
}

#[test]
fn urdf_with_meshes_and_a_package_root_loads_and_solves() {
    let dir = setup();
    let urdf = dir.path().join("robot/tiny.urdf");
    let root = dir.path().join("pkgs");
    let (urdf, root) = (urdf.to_str().unwrap(), root.to_str().unwrap());
    let output = harness(&["robot", "info", "--urdf", urdf, "--package-root", root]);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = stdout(&output);
    assert!(
        text.contains("mesh package://tiny_description/meshes/base.stl (1 triangles)"),
        "{text}"
    );
    assert!(
        text.contains("mesh meshes/tool.obj (1 triangles)"),
        "{text}"
    );
    let output = harness(&[
        "robot",
        "fk",
        "--urdf",
        urdf,
        "--package-root",
        root,
        "--joints",
        "0.2",
        "--frame",
        "tool",
    ]);
    assert!(
        stdout(&output).contains("position (m): 0.200000 0.000000 0.500000"),
        "{}",
        stdout(&output)
    );
}

#[test]
fn a_missing_mesh_is_named_with_its_link() {
    let dir = setup();
    std::fs::remove_file(dir.path().join("robot/meshes/tool.obj")).unwrap();
    let urdf = dir.path().join("robot/tiny.urdf");
    let root = dir.path().join("pkgs");
    let output = harness(&[
        "robot",
        "info",
        "--urdf",
        urdf.to_str().unwrap(),
        "--package-root",
        root.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(2));
    let message = stderr(&output);
    assert!(
        message.contains("meshes/tool.obj") && message.contains("link 'tool'"),
        "{message}"
    );
}

#[test]
fn a_package_path_without_package_root_says_what_to_pass() {
    let dir = setup();
    let urdf = dir.path().join("robot/tiny.urdf");
    let output = harness(&["robot", "info", "--urdf", urdf.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2));
    assert!(
        stderr(&output).contains("--package-root"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn malformed_urdfs_give_clear_errors_and_exit_2() {
    let limit = r#"<limit lower="-1" upper="1" velocity="1" effort="1"/>"#;
    let cases = [
        ("invalid_xml", "<robot name=\"r\"><link name=\"a\">".to_string(), "not valid URDF XML"),
        (
            "missing_parent",
            format!(r#"<robot name="r"><link name="b"/><joint name="j" type="revolute"><parent link="ghost"/><child link="b"/>{limit}</joint></robot>"#),
            "parent link 'ghost' does not exist",
        ),
        (
            "missing_child",
            r#"<robot name="r"><link name="a"/><joint name="j" type="fixed"><parent link="a"/><child link="ghost"/></joint></robot>"#.to_string(),
            "child link 'ghost' does not exist",
        ),
        (
            "loop",
            r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
               <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
               <joint name="bc" type="fixed"><parent link="b"/><child link="c"/></joint>
               <joint name="ca" type="fixed"><parent link="c"/><child link="b"/></joint></robot>"#.to_string(),
            "kinematic loop",
        ),
        (
            "unknown_type",
            r#"<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="ball"><parent link="a"/><child link="b"/></joint></robot>"#.to_string(),
            "unknown variant `ball`",
        ),
        (
            "non_finite_limit",
            r#"<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/><child link="b"/><limit lower="-inf" upper="1" velocity="1" effort="1"/></joint></robot>"#.to_string(),
            "limit lower must be a finite number",
        ),
        (
            "mimic_missing",
            format!(r#"<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/><child link="b"/>{limit}<mimic joint="nobody"/></joint></robot>"#),
            "<mimic joint=\"nobody\"> names a joint that does not exist",
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (name, xml, needle) in cases {
        let path = dir.path().join(format!("{name}.urdf"));
        std::fs::write(&path, xml).unwrap();
        for command in [
            &["robot", "info"][..],
            &["robot", "fk", "--joints", "0"],
            &["robot", "ik", "--pose", "0,0,0,1,0,0,0"],
        ] {
            let mut args = command.to_vec();
            args.extend(["--urdf", path.to_str().unwrap()]);
            let output = harness(&args);
            let message = stderr(&output);
            assert_eq!(
                output.status.code(),
                Some(2),
                "{name} {command:?}: {message}"
            );
            assert!(
                message.contains(needle),
                "{name}: {message:?} lacks {needle:?}"
            );
            assert!(
                message.contains(&format!("{name}.urdf")),
                "{name}: the message names no file: {message}"
            );
            assert!(!message.contains("panicked"), "{name} panicked: {message}");
        }
    }
}
