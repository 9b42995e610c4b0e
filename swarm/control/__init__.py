"""Closed-loop addressing: a designed schedule played in rounds, re-planned after each round
from the tracked positions, with the field gain learned from the displacements.

Modules: spec ([control] section), rounds (the field of a round, the swimmers under it),
estimate (the gain posterior), controller (the decisions), setup (from a scenario),
protocol (the JSON-lines messages), loop (the simulated loop and its open/closed comparison).
"""
