"""Getting corrections onto the robot: Lua for DobotStudio Pro projects."""
