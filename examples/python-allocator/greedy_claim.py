"""Greedy nearest-unclaimed with claims as messages: GREEDY (examples/allocator-plugin) in Python.

Each robot goes to the valid task nearest to it (Manhattan distance) that no peer has claimed more
cheaply, and announces its choice as a claim (cell, cost, time). A robot that hears a cheaper claim (or
an equally cheap one from a lower robot id) on its own goal drops the goal and chooses again. Claims
older than claim_timeout_s of virtual time are forgotten.

params:
  claim_timeout_s  > 0, default 60      how long a peer's claim counts (virtual seconds)
  tie_break        lower_cell | random  between equally near tasks: the first in y-major order, or a
                                        uniform pick from the robot's own stream (robot.random())
  protect_claims   false | true         claims travel as acbba_entry (lossy) or collision_intent
"""
import struct

import mrtb_allocator as mrtb

CLAIM = struct.Struct("<Biidd")  # kind 1, x, y, cost, time: little-endian, fixed width


class GreedyClaim(mrtb.Allocator):
    @classmethod
    def resolve_params(cls, params):
        known = {"claim_timeout_s", "tie_break", "protect_claims"}
        for k in params:
            if k not in known:
                raise ValueError(f"params.{k}: unknown (known: claim_timeout_s, tie_break, protect_claims)")
        try:
            timeout = float(params.get("claim_timeout_s", "60"))
        except ValueError:
            raise ValueError(f"params.claim_timeout_s: must be a number (got '{params['claim_timeout_s']}')")
        if not timeout > 0:
            raise ValueError("params.claim_timeout_s: must be > 0")
        tie = params.get("tie_break", "lower_cell")
        if tie not in ("lower_cell", "random"):
            raise ValueError(f"params.tie_break: must be lower_cell or random (got '{tie}')")
        protect = params.get("protect_claims", "false")
        if protect not in ("true", "false"):
            raise ValueError(f"params.protect_claims: must be true or false (got '{protect}')")
        return {"claim_timeout_s": params.get("claim_timeout_s", "60"), "tie_break": tie, "protect_claims": protect}

    def __init__(self, params, bundle_length):  # one task at a time: B is not used
        super().__init__(params, bundle_length)
        self.timeout = float(params["claim_timeout_s"])
        self.random_tie = params["tie_break"] == "random"
        self.category = mrtb.COLLISION_INTENT if params["protect_claims"] == "true" else mrtb.ACBBA_ENTRY
        self.peers = {}  # sender -> (cell, cost, time)
        self.mine = None
        self.announce = False

    @staticmethod
    def better(cost_a, id_a, cost_b, id_b):
        return cost_a < cost_b or (cost_a == cost_b and id_a < id_b)

    def beaten(self, robot, cell, cost):
        return any(c == cell and robot.now - t <= self.timeout and self.better(pc, j, float(cost), robot.rid)
                   for j, (c, pc, t) in sorted(self.peers.items()))

    def choose_goal(self, robot):
        px, py = robot.pos
        best, best_cost = [], 0
        for c in robot.valid_tasks():  # y-major
            cost = abs(c[0] - px) + abs(c[1] - py)
            if self.beaten(robot, c, cost):
                continue
            if not best or cost < best_cost:
                best, best_cost = [c], cost
            elif cost == best_cost:
                best.append(c)
        if not best:
            self.mine = None
            return None
        pick = 0
        if self.random_tie and len(best) > 1:
            pick = min(len(best) - 1, int(robot.random() * len(best)))
        self.mine = (best[pick], float(best_cost), robot.now)
        self.announce = True
        return best[pick]

    def outbound(self, robot):
        if not self.announce or self.mine is None:
            return
        self.announce = False
        (x, y), cost, t = self.mine
        robot.publish(self.category, CLAIM.pack(1, x, y, cost, t))

    def receive(self, robot, message):
        kind, x, y, cost, t = CLAIM.unpack(message.data)
        if kind != 1:
            raise ValueError(f"unknown claim kind {kind}")
        if not 0 <= message.sender < robot.robot_count:
            return
        self.peers[message.sender] = ((x, y), cost, t)
        goal = robot.current_goal
        if goal is not None and self.mine is not None and goal == (x, y) and \
                self.better(cost, message.sender, self.mine[1], robot.rid):
            robot.clear_current_goal()
            self.mine = None

    def recover_stalled(self, robot):
        had = bool(self.peers)
        self.peers.clear()
        return had
