//! The benchmark tasks: scene descriptions, seeded randomisation, instructions, success conditions
//! over a world view, and scripted experts.
//!
//! Empty for now: the task interface and the seven RLBench tasks arrive with issue [D] (#5), the
//! three real-world Franka tasks with [E] (#6). See the README's architecture section.
