"""Placement algorithms, one per file: greedy (static and local search), IQL, DQN."""
