//! A small, quick incline case shared by the CLI and report tests.

/// Disk of Ke & Bray, two friction angles, 1 s; passes every check.
pub const SMALL: &str = r#"
id = "small-disk"
kind = "incline"
title = "Small disk"
reference = "test"

[particle]
shape = "disk"
diameter = 2.0
density = 2650.0

[contact]
model = "linear"
normal_stiffness = 1e10
shear_stiffness = 1e9
damping_ratio = 0.3

[incline]
angle_deg = 45.0
friction_deg = [10.0, 30.0]
duration = 1.0

[numerics]
timestep = 2e-6
output_interval = 0.1

[tolerances]
rotation_at_end = 5e-3
angular_velocity_at_end = 5e-3
velocity_at_end = 5e-3
slip_ratio = 5e-3
"#;
