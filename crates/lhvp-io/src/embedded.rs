//! Copies of the default robot and scenes, built into the binary.

/// `(path relative to the repository root, contents)`.
pub const FILES: &[(&str, &str)] = &[
    (
        "hw/spot/robot.toml",
        include_str!("../../../hw/spot/robot.toml"),
    ),
    (
        "hw/spot/robot.urdf",
        include_str!("../../../hw/spot/robot.urdf"),
    ),
    (
        "hw/spot/limits.toml",
        include_str!("../../../hw/spot/limits.toml"),
    ),
    (
        "hw/spot/camera.toml",
        include_str!("../../../hw/spot/camera.toml"),
    ),
    (
        "config/planner.toml",
        include_str!("../../../config/planner.toml"),
    ),
    (
        "config/scenes/triangle.toml",
        include_str!("../../../config/scenes/triangle.toml"),
    ),
    (
        "config/scenes/linear.toml",
        include_str!("../../../config/scenes/linear.toml"),
    ),
];

/// The default robot config.
pub const DEFAULT_ROBOT: &str = "hw/spot/robot.toml";

/// The default planner settings.
pub const DEFAULT_PLANNER: &str = "config/planner.toml";

/// The built-in scene names.
pub const SCENES: &[&str] = &["triangle", "linear"];

/// The contents of an embedded file.
pub fn get(path: &str) -> Option<&'static str> {
    FILES.iter().find(|(p, _)| *p == path).map(|(_, c)| *c)
}
