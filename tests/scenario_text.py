"""The text of a good scenario file (two aircraft crossing at 100 m/s), shared by the tests of
``scenarios`` and of ``ptcot detect``."""

GOOD = """
name = "crossing"
horizon = 300

[[aircraft]]
name = "UAV"
position = [-10000, 10000]
velocity = [100, 0]
radius = 1000

[[aircraft]]
name = "target"
position = [0, 20000]
speed = 100
heading_deg = -90
radius = 1000

[limits]
v_min = 50
v_max = 200
turn_rate_max_deg = 3
"""
