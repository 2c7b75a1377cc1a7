"""Obstacle monitor and Fuzzy-Optimized Q-Learning (FOQL) checkerboard planner."""
