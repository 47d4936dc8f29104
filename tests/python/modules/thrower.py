"""Test allocator: nearest, but raises in the call named by params.throw_in at its call throw_at."""
from mrtb_allocator import Allocator


class Thrower(Allocator):
    @classmethod
    def resolve_params(cls, params):
        call = params.get("throw_in", "choose_goal")
        if call not in ("choose_goal", "outbound", "init", "none"):
            raise ValueError(f"params.throw_in: must be choose_goal, outbound, init or none (got '{call}')")
        at = int(params.get("throw_at", "3"))
        if at < 1:
            raise ValueError("params.throw_at: must be >= 1")
        return {"throw_in": call, "throw_at": at}

    def __init__(self, params, bundle_length):
        super().__init__(params, bundle_length)
        if params["throw_in"] == "init":
            raise RuntimeError("refusing to start (test)")
        self.calls = 0

    def count(self, call):
        if self.params["throw_in"] == call:
            self.calls += 1
            if self.calls == int(self.params["throw_at"]):
                return 1 // 0

    def choose_goal(self, robot):
        self.count("choose_goal")
        tasks = robot.valid_tasks()
        px, py = robot.pos
        return min(tasks, key=lambda c: (abs(c[0] - px) + abs(c[1] - py), c[1], c[0])) if tasks else None

    def outbound(self, robot):
        self.count("outbound")
