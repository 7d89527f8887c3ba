"""Pure numpy geometry, kinematics and statistics."""
