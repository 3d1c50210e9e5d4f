//! The benchmark tasks: scene descriptions, seeded randomisation, instructions, success conditions
//! over a world view, and scripted experts.
//!
//! - [`scene`]: what a task declares (bodies, object joints, sensor volumes, cameras, the robot);
//! - [`view`]: what a task may ask of the running world;
//! - [`task`]: the task interface and the episode it builds; [`conditions`]: RLBench's success
//!   conditions; [`placement`]: RLBench's placement randomisation;
//! - [`rlbench`]: the RLBench tasks of the MinD paper; [`real`]: its real-world Franka tasks. A new
//!   task is one file in one of them.

pub mod cameras;
pub mod conditions;
pub mod placement;
pub mod real;
pub mod rlbench;
pub mod room;
pub mod scene;
pub mod task;
pub mod view;

pub use cameras::{legacy_camera, rlbench_cameras, wrist_camera};
pub use conditions::Condition;
pub use scene::*;
pub use task::{episode, Episode, Keyframe, Suite, Task};
pub use view::WorldView;

/// Every task, in the paper's order.
pub fn all() -> Vec<Box<dyn Task>> {
    vec![
        Box::new(rlbench::close_box::CloseBox),
        Box::new(rlbench::toilet_seat_down::ToiletSeatDown),
        Box::new(rlbench::sweep_to_dustpan::SweepToDustpan),
        Box::new(rlbench::put_rubbish_in_bin::PutRubbishInBin),
        Box::new(rlbench::phone_on_base::PhoneOnBase),
        Box::new(rlbench::take_umbrella_out_of_umbrella_stand::TakeUmbrellaOutOfUmbrellaStand),
        Box::new(rlbench::close_laptop_lid::CloseLaptopLid),
        Box::new(real::pick_and_place::PickAndPlace),
        Box::new(real::unplug_charger::UnplugCharger),
        Box::new(real::wipe_whiteboard::WipeWhiteboard),
    ]
}

/// A task by name.
pub fn find(name: &str) -> Option<Box<dyn Task>> {
    all().into_iter().find(|t| t.name() == name)
}

/// A task by name, or an error that lists the known ones.
pub fn lookup(name: &str) -> Result<Box<dyn Task>, String> {
    find(name).ok_or_else(|| {
        let known: Vec<&str> = all().iter().map(|t| t.name()).collect();
        format!("unknown task '{name}'; the tasks are {}", known.join(", "))
    })
}

/// A variation of `task` by index or name, or an error that lists them.
pub fn find_variation(task: &dyn Task, variation: &str) -> Result<usize, String> {
    let names: Vec<String> = (0..task.variations())
        .map(|v| task.variation_name(v))
        .collect();
    if let Some(v) = names.iter().position(|n| n == variation) {
        return Ok(v);
    }
    match variation.parse::<usize>() {
        Ok(v) if v < names.len() => Ok(v),
        _ => Err(format!(
            "{} has no variation '{variation}'; its variations are {}",
            task.name(),
            names
                .iter()
                .enumerate()
                .map(|(i, n)| if *n == i.to_string() {
                    n.clone()
                } else {
                    format!("{i} ({n})")
                })
                .collect::<Vec<_>>()
                .join(", ")
        )),
    }
}
