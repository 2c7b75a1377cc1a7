"""nao_safety: the last line of defence between the velocity source and the robot (safety_stop node)."""
