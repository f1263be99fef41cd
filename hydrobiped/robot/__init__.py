"""The biped: MJCF model, gait plan, inverse kinematics, hydraulic hips and the
walk (docs/robot.md)."""
