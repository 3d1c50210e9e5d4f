//! Robot descriptions: URDF files, the STL, OBJ and COLLADA meshes they refer to, and the
//! `--joints` and `--pose` values of `harness robot`.

use std::ffi::OsString;
use std::os::unix::ffi::OsStringExt;
use std::path::PathBuf;

use clap::Parser;
use harness::cli::robot::{fk_report, target_pose, RobotCommand};
use harness::cli::{Cli, Command};
use robots::{load_urdf_file, LoadOptions};

use super::{mentions, Scratch, Target};

const PANDA: &str = include_str!("../../../robots/assets/franka_panda/panda.urdf");
const TINY: &str = include_str!("../../../examples/urdf/tiny_description/urdf/tiny.urdf");
const BASE_STL: &str = include_str!("../../../examples/urdf/tiny_description/meshes/base.stl");
const ARM_OBJ: &str = include_str!("../../../examples/urdf/tiny_description/meshes/arm.obj");

/// A tetrahedron in COLLADA 1.4, the smallest document mesh-loader reads as a mesh.
const TETRA_DAE: &str = r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="tetra-mesh" name="tetra">
      <mesh>
        <source id="tetra-positions">
          <float_array id="tetra-positions-array" count="12">0 0 0 0.1 0 0 0 0.1 0 0 0 0.1</float_array>
          <technique_common>
            <accessor source="#tetra-positions-array" count="4" stride="3">
              <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
            </accessor>
          </technique_common>
        </source>
        <vertices id="tetra-vertices"><input semantic="POSITION" source="#tetra-positions"/></vertices>
        <triangles count="4"><input semantic="VERTEX" source="#tetra-vertices" offset="0"/><p>0 2 1 0 1 3 0 3 2 1 2 3</p></triangles>
      </mesh>
    </geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="Scene"><node id="tetra" name="tetra"><instance_geometry url="#tetra-mesh"/></node></visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#Scene"/></scene>
</COLLADA>
"##;

/// A 12-triangle box as binary STL (80-byte header, count, then 50 bytes per triangle).
fn binary_stl() -> Vec<u8> {
    let corner = |i: usize| {
        [
            if i & 1 == 0 { -0.05f32 } else { 0.05 },
            if i & 2 == 0 { -0.05 } else { 0.05 },
            if i & 4 == 0 { 0.0 } else { 0.1 },
        ]
    };
    let faces = [
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    let mut out = vec![0u8; 80];
    out[..11].copy_from_slice(b"binary cube");
    out.extend_from_slice(&(faces.len() as u32).to_le_bytes());
    for face in faces {
        out.extend_from_slice(&[0u8; 12]);
        for i in face {
            for c in corner(i) {
                out.extend_from_slice(&c.to_le_bytes());
            }
        }
        out.extend_from_slice(&[0, 0]);
    }
    out
}

/// The tiny example robot in a scratch package root, with `mesh` (a file name under its
/// `meshes/`) as the base link's geometry.
struct TinyRobot {
    scratch: Scratch,
    urdf: PathBuf,
    options: LoadOptions,
}

impl TinyRobot {
    fn new(mesh: &str) -> TinyRobot {
        let scratch = Scratch::new();
        scratch.write("tiny_description/meshes/base.stl", BASE_STL.as_bytes());
        scratch.write("tiny_description/meshes/arm.obj", ARM_OBJ.as_bytes());
        scratch.write("tiny_description/meshes/tetra.dae", TETRA_DAE.as_bytes());
        let urdf = TINY.replace("meshes/base.stl", &format!("meshes/{mesh}"));
        let path = scratch.write("tiny_description/urdf/tiny.urdf", urdf.as_bytes());
        let options = LoadOptions {
            package_root: Some(scratch.path("")),
        };
        TinyRobot {
            scratch,
            urdf: path,
            options,
        }
    }

    fn load(&self) -> Result<(), String> {
        load_urdf_file(&self.urdf, &self.options)
            .map(|_| ())
            .map_err(|e| e.to_string())
    }
}

fn urdf_target() -> Target {
    let robot = TinyRobot::new("base.stl");
    let path = robot.urdf.clone();
    Target {
        name: &"urdf",
        reads: "a URDF file (`--urdf`)",
        seeds: vec![PANDA.as_bytes().to_vec(), TINY.as_bytes().to_vec()],
        decode: Box::new(move |bytes| {
            std::fs::write(&robot.urdf, bytes).expect("a scratch file");
            robot.load()
        }),
        names_input: Box::new(move |m| mentions(m, &path)),
    }
}

fn mesh_target(
    name: &'static &'static str,
    reads: &'static str,
    file: &'static str,
    seeds: Vec<Vec<u8>>,
) -> Target {
    let robot = TinyRobot::new(file);
    let mesh = robot
        .scratch
        .path(&format!("tiny_description/meshes/{file}"));
    Target {
        name,
        reads,
        seeds,
        decode: Box::new(move |bytes| {
            std::fs::write(&mesh, bytes).expect("a scratch file");
            robot.load()
        }),
        names_input: Box::new(move |m| m.contains(&format!("meshes/{file}"))),
    }
}

/// `harness robot ARGS...` parsed as the binary parses it, `value` as the last argument.
fn parse(args: &[&str], value: &[u8]) -> Result<RobotCommand, String> {
    let mut argv: Vec<OsString> = ["harness", "robot"]
        .iter()
        .chain(args)
        .map(OsString::from)
        .collect();
    argv.push(OsString::from_vec(value.to_vec()));
    match Cli::try_parse_from(argv)
        .map_err(|e| e.to_string())?
        .command
    {
        Some(Command::Robot(command)) => Ok(command),
        other => Err(format!("not a robot command: {other:?}")),
    }
}

fn joints_target() -> Target {
    Target {
        name: &"joints",
        reads: "`harness robot fk --joints`",
        seeds: vec![
            b"0,-0.785,0,-2.356,0,1.571,0.785".to_vec(),
            b"0.1,0.2,0.3,-1.5,0.4,1.2,0.5,0.04".to_vec(),
        ],
        decode: Box::new(|bytes| match parse(&["fk", "--joints"], bytes)? {
            RobotCommand::Fk {
                source,
                joints,
                frame,
                ..
            } => fk_report(&source, &joints, &frame)
                .map(|_| ())
                .map_err(|e| e.to_string()),
            other => Err(format!("parsed as {other:?}")),
        }),
        names_input: Box::new(|m| m.contains("--joints") || m.contains("<JOINTS>")),
    }
}

fn pose_target() -> Target {
    Target {
        name: &"pose",
        reads: "`harness robot ik --pose`",
        seeds: vec![
            b"0.5,0,0.4,0,1,0,0".to_vec(),
            b"0.3,-0.2,0.6,0.707,0.707,0,0".to_vec(),
        ],
        decode: Box::new(|bytes| match parse(&["ik", "--pose"], bytes)? {
            RobotCommand::Ik { pose, .. } => {
                target_pose(&pose).map(|_| ()).map_err(|e| e.to_string())
            }
            other => Err(format!("parsed as {other:?}")),
        }),
        names_input: Box::new(|m| m.contains("--pose") || m.contains("<POSE>")),
    }
}

pub(super) fn targets() -> Vec<Target> {
    vec![
        urdf_target(),
        mesh_target(
            &"mesh_stl",
            "an STL mesh a URDF names (ASCII and binary)",
            "base.stl",
            vec![BASE_STL.as_bytes().to_vec(), binary_stl()],
        ),
        mesh_target(
            &"mesh_obj",
            "an OBJ mesh a URDF names",
            "arm.obj",
            vec![ARM_OBJ.as_bytes().to_vec()],
        ),
        mesh_target(
            &"mesh_dae",
            "a COLLADA mesh a URDF names",
            "tetra.dae",
            vec![TETRA_DAE.as_bytes().to_vec()],
        ),
        joints_target(),
        pose_target(),
    ]
}
