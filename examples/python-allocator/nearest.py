"""NEAREST in Python: the port of mrtb's built-in nearest allocator (robot/src/nearest.cpp).

Go to the nearest valid task (Manhattan distance from the robot); ties go to the lower cell, (x, y)
compared as mrtb's Cell compares them: x first, then y (Python's tuple order). No state, no messages. Its tables equal the built-in `nearest` allocator's (tests/python).
"""
from mrtb_allocator import Allocator


class Nearest(Allocator):
    def choose_goal(self, robot):
        px, py = robot.pos
        best, best_d = None, 0
        for c in robot.valid_tasks():
            d = abs(c[0] - px) + abs(c[1] - py)
            if best is None or d < best_d or (d == best_d and c < best):
                best, best_d = c, d
        return best
