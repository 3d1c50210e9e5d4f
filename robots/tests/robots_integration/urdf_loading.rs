//! Third-party URDFs with meshes, and malformed URDFs: each gives a model or a clear error.

use std::path::Path;

use robots::{load_urdf_file, load_urdf_str, Geometry, LoadOptions, UrdfError};

/// A binary STL tetrahedron, `scale` m across.
pub fn write_binary_stl(path: &Path, scale: f32) {
    let v = [
        [0.0, 0.0, 0.0],
        [scale, 0.0, 0.0],
        [0.0, scale, 0.0],
        [0.0, 0.0, scale],
    ];
    let faces = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
    let mut bytes = vec![0u8; 80];
    bytes.extend_from_slice(&(faces.len() as u32).to_le_bytes());
    for f in faces {
        bytes.extend_from_slice(&[0u8; 12]);
        for i in f {
            for c in v[i] {
                bytes.extend_from_slice(&c.to_le_bytes());
            }
        }
        bytes.extend_from_slice(&[0u8; 2]);
    }
    std::fs::write(path, bytes).unwrap();
}

/// An OBJ unit-ish cube (12 triangles), `half` m half-extent.
pub fn write_obj_cube(path: &Path, half: f32) {
    let mut text = String::from("# cube\no cube\n");
    for i in 0..8 {
        let s = |bit: i32| if i & bit != 0 { half } else { -half };
        text += &format!("v {} {} {}\n", s(1), s(2), s(4));
    }
    for f in [
        "1 3 4 2", "5 6 8 7", "1 2 6 5", "3 7 8 4", "1 5 7 3", "2 4 8 6",
    ] {
        let idx: Vec<&str> = f.split(' ').collect();
        text += &format!(
            "f {} {} {}\nf {} {} {}\n",
            idx[0], idx[1], idx[2], idx[0], idx[2], idx[3]
        );
    }
    std::fs::write(path, text).unwrap();
}

const MESH_URDF: &str = r#"<?xml version="1.0"?>
<robot name="mesh_arm">
  <link name="base">
    <visual><geometry><mesh filename="package://my_robot/meshes/base.stl"/></geometry></visual>
    <collision><geometry><mesh filename="package://my_robot/meshes/base.stl"/></geometry></collision>
  </link>
  <link name="arm">
    <inertial><mass value="1.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <visual><geometry><mesh filename="meshes/arm.obj" scale="2 2 2"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/arm.obj" scale="2 2 2"/></geometry></collision>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="1" effort="10"/>
  </joint>
</robot>
"#;

/// Lays out a package root `<dir>/pkgs/my_robot/meshes/base.stl` and `<dir>/urdf/meshes/arm.obj`.
fn mesh_robot_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("pkgs/my_robot/meshes")).unwrap();
    std::fs::create_dir_all(dir.path().join("urdf/meshes")).unwrap();
    write_binary_stl(&dir.path().join("pkgs/my_robot/meshes/base.stl"), 0.2);
    write_obj_cube(&dir.path().join("urdf/meshes/arm.obj"), 0.05);
    std::fs::write(dir.path().join("urdf/robot.urdf"), MESH_URDF).unwrap();
    dir
}

#[test]
fn third_party_urdf_with_stl_obj_and_package_paths_loads() {
    let dir = mesh_robot_dir();
    let options = LoadOptions {
        package_root: Some(dir.path().join("pkgs")),
    };
    let model = load_urdf_file(&dir.path().join("urdf/robot.urdf"), &options).unwrap();
    assert_eq!(model.links.len(), 2);
    assert_eq!(model.dofs.len(), 1);
    let Geometry::Mesh(stl) = &model.links[0].collisions[0].geometry else {
        panic!("base collision is a mesh")
    };
    assert_eq!(stl.triangles.len(), 4);
    assert!((stl.bounds().1.x - 0.2).abs() < 1e-6);
    let Geometry::Mesh(obj) = &model.links[1].collisions[0].geometry else {
        panic!("arm collision is a mesh")
    };
    assert_eq!(obj.triangles.len(), 12);
    // scale="2 2 2" applied: half-extent 0.05 -> 0.1.
    assert!((obj.bounds().1.z - 0.1).abs() < 1e-6, "{:?}", obj.bounds());
    // Visual and collision share the one loaded mesh.
    let Geometry::Mesh(visual) = &model.links[1].visuals[0].geometry else {
        panic!()
    };
    assert!(std::sync::Arc::ptr_eq(visual, obj));
}

#[test]
fn missing_mesh_is_an_error_naming_the_file_and_link() {
    let dir = mesh_robot_dir();
    std::fs::remove_file(dir.path().join("urdf/meshes/arm.obj")).unwrap();
    let options = LoadOptions {
        package_root: Some(dir.path().join("pkgs")),
    };
    let err = load_urdf_file(&dir.path().join("urdf/robot.urdf"), &options).unwrap_err();
    let message = err.to_string();
    assert!(matches!(err, UrdfError::Mesh { .. }), "{message}");
    assert!(
        message.contains("meshes/arm.obj")
            && message.contains("link 'arm'")
            && message.contains("no such file"),
        "{message}"
    );
}

#[test]
fn unparseable_mesh_is_an_error_naming_the_file() {
    let dir = mesh_robot_dir();
    std::fs::write(
        dir.path().join("urdf/meshes/arm.obj"),
        "this is not a mesh\n",
    )
    .unwrap();
    let options = LoadOptions {
        package_root: Some(dir.path().join("pkgs")),
    };
    let message = load_urdf_file(&dir.path().join("urdf/robot.urdf"), &options)
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("meshes/arm.obj") && message.contains("link 'arm'"),
        "{message}"
    );
}

#[test]
fn package_path_without_a_package_root_says_what_to_pass() {
    let dir = mesh_robot_dir();
    let message = load_urdf_file(&dir.path().join("urdf/robot.urdf"), &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("--package-root")
            && message.contains("my_robot")
            && message.contains("link 'base'"),
        "{message}"
    );
}

fn load(xml: &str) -> Result<robots::RobotModel, UrdfError> {
    load_urdf_str(xml, "test.urdf", Path::new("."), &LoadOptions::default())
}

fn two_links(joint: &str) -> String {
    format!(r#"<robot name="r"><link name="a"/><link name="b"/>{joint}</robot>"#)
}

fn assert_error(xml: &str, needles: &[&str]) {
    let message = match load(xml) {
        Ok(_) => panic!("expected an error for:\n{xml}"),
        Err(err) => err.to_string(),
    };
    for needle in needles {
        assert!(
            message.contains(needle),
            "message {message:?} lacks {needle:?}"
        );
    }
    assert!(
        message.contains("test.urdf"),
        "message {message:?} names no file"
    );
}

#[test]
fn invalid_xml_is_rejected() {
    assert_error(
        "<robot name=\"r\"><link name=\"a\"></robot>",
        &["not valid URDF XML"],
    );
    assert_error("", &["not valid URDF XML"]);
    assert_error("{\"not\": \"xml\"}", &["not valid URDF XML"]);
}

#[test]
fn joint_with_missing_parent_or_child_is_rejected() {
    let limit = r#"<limit lower="-1" upper="1" velocity="1" effort="1"/>"#;
    assert_error(
        &two_links(&format!(
            r#"<joint name="j" type="revolute"><parent link="nope"/><child link="b"/>{limit}</joint>"#
        )),
        &["joint 'j'", "parent link 'nope' does not exist"],
    );
    assert_error(
        &two_links(
            r#"<joint name="j" type="fixed"><parent link="a"/><child link="gone"/></joint>"#,
        ),
        &["joint 'j'", "child link 'gone' does not exist"],
    );
}

#[test]
fn kinematic_loops_are_rejected() {
    // b has two parents.
    let xml = r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
        <joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint>
        <joint name="j2" type="fixed"><parent link="c"/><child link="b"/></joint>
        <joint name="j3" type="fixed"><parent link="a"/><child link="c"/></joint></robot>"#;
    assert_error(xml, &["kinematic loop", "link 'b'", "j1", "j2"]);
    // A pure cycle: no root at all.
    let xml = r#"<robot name="r"><link name="a"/><link name="b"/>
        <joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint>
        <joint name="j2" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#;
    assert_error(xml, &["kinematic loop"]);
    // A cycle beside a valid root.
    let xml = r#"<robot name="r"><link name="root"/><link name="a"/><link name="b"/>
        <joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint>
        <joint name="j2" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#;
    assert_error(xml, &["kinematic loop", "j1", "j2"]);
    assert_error(
        &two_links(
            r#"<joint name="self" type="fixed"><parent link="a"/><child link="a"/></joint>"#,
        ),
        &["itself"],
    );
}

#[test]
fn unknown_joint_type_is_rejected() {
    assert_error(
        &two_links(r#"<joint name="j" type="hinge"><parent link="a"/><child link="b"/></joint>"#),
        &["not valid URDF XML"],
    );
}

#[test]
fn non_finite_limits_are_rejected() {
    for (lower, upper) in [("-inf", "1"), ("0", "NaN"), ("-1", "inf")] {
        assert_error(
            &two_links(&format!(
                r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
                   <limit lower="{lower}" upper="{upper}" velocity="1" effort="1"/></joint>"#
            )),
            &["joint 'j'", "finite"],
        );
    }
    assert_error(
        &two_links(
            r#"<joint name="j" type="prismatic"><parent link="a"/><child link="b"/>
               <limit lower="0" upper="1" velocity="inf" effort="1"/></joint>"#,
        ),
        &["joint 'j'", "velocity"],
    );
    assert_error(
        &two_links(
            r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/>
               <limit lower="1" upper="-1" velocity="1" effort="1"/></joint>"#,
        ),
        &["joint 'j'", "above upper"],
    );
}

#[test]
fn mimic_of_a_missing_joint_is_rejected() {
    assert_error(
        &two_links(
            r#"<joint name="j" type="prismatic"><parent link="a"/><child link="b"/>
               <limit lower="0" upper="1" velocity="1" effort="1"/><mimic joint="ghost"/></joint>"#,
        ),
        &["joint 'j'", "ghost", "does not exist"],
    );
}

#[test]
fn other_bad_values_are_rejected() {
    assert_error(
        &two_links(
            r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 0"/>
               <limit lower="0" upper="1" velocity="1" effort="1"/></joint>"#,
        ),
        &["joint 'j'", "axis"],
    );
    assert_error(
        r#"<robot name="r"><link name="a"><inertial><mass value="-2"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link></robot>"#,
        &["link 'a'", "mass"],
    );
    assert_error(
        r#"<robot name="r"><link name="a"><collision><origin xyz="nan 0 0"/><geometry><sphere radius="1"/></geometry></collision></link></robot>"#,
        &["link 'a'", "non-finite"],
    );
    assert_error(
        r#"<robot name="r"><link name="a"><collision><geometry><box size="1 -1 1"/></geometry></collision></link></robot>"#,
        &["link 'a'", "box size y"],
    );
    assert_error(
        r#"<robot name="r"><link name="a"/><link name="a"/></robot>"#,
        &["two links are named 'a'"],
    );
    assert_error(
        r#"<robot name="r"><link name="a"/><link name="b"/></robot>"#,
        &["2 root links"],
    );
}

#[test]
fn mimic_and_continuous_joints_load() {
    let xml = r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
        <joint name="wheel" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 1 0"/></joint>
        <joint name="follower" type="continuous"><parent link="b"/><child link="c"/><axis xyz="0 1 0"/>
          <mimic joint="wheel" multiplier="-2" offset="0.5"/></joint></robot>"#;
    let model = load(xml).unwrap();
    assert_eq!(model.dof_names(), vec!["wheel"]);
    let positions = model.joint_positions(&[1.0]);
    assert_eq!(positions, vec![1.0, -1.5]);
    assert!(model.joints[0].limits.lower.is_infinite());
}
