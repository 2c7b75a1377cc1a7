"""Fractional-order PI^alpha controller that tracks the planned path on /cmd_vel."""
