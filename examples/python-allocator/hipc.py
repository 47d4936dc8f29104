"""HIPC in Python: the port of mrtb's built-in HIPC allocator (robot/src/hipc.cpp, model.md §11).

Implicit coordination through local team prediction: each robot runs a greedy team-level allocation
over itself and its predictable peers (those whose `state` arrived and whose first-task predictions
were not wrong 3+ times), keeps only its own portion (at most B cells) and claims it in a
winner/bid/time table shared through `hipc_entry` messages. Its tables equal the built-in HIPC's
(tests/python), which is what makes it the test that the Python interface is complete and exact:

* the messages travel as the channel category HIPC_ENTRY and have the built-in `hipc_entry`'s size on
  the wire (the encoding below has the IDL struct's fields; the host adds the same header);
* the shell's receive filter of built-in allocation messages (a claim about a cell that is no longer
  an active task is ignored, a release is not) is applied here, since plugin messages carry no cell
  the shell could read;
* the collision trigger reads robot.collision_avoidance_active.

params (the built-in's allocator keys):
  max_candidate_cells  >= 1, default all   consider only the best N valid task cells
  hipc_stall_recovery  mark_peers | reset_only (default mark_peers)
"""
import struct

import mrtb_allocator as mrtb

REWARD_FACTOR = 5.0
BAD_PRED_LIMIT = 3
PREDICTION_TOLERANCE_CELLS = 0
NO_BID = -1e18
NO_TIME = -1e18
EPS = 1e-9
NONE = -1

# hipc_entry: sender, cell x, y, winner present, winner, bid, timestamp, order, has_bundle, removed,
# then the bundle cells (x, y each). 39 + 8 n bytes: with the host's 4-byte length of a plugin payload
# that is the IDL HipcEntry's size (its cell sequence carries that length itself).
HEAD = struct.Struct("<iiiBiddiBB")
CELL = struct.Struct("<ii")


def manhattan(a, b):
    return abs(a[0] - b[0]) + abs(a[1] - b[1])


def encode(sender, cell, winner, bid, timestamp, order, has_bundle, bundle_cells, removed):
    head = HEAD.pack(sender, cell[0], cell[1], winner is not None, NONE if winner is None else winner, bid,
                     timestamp, order, has_bundle, removed)
    return head + b"".join(CELL.pack(x, y) for x, y in bundle_cells)


def decode(data):
    sender, x, y, has_winner, winner, bid, timestamp, order, has_bundle, removed = HEAD.unpack_from(data)
    rest = len(data) - HEAD.size
    if rest % CELL.size:
        raise ValueError(f"hipc_entry of {len(data)} bytes")
    cells = [CELL.unpack_from(data, HEAD.size + k * CELL.size) for k in range(rest // CELL.size)]
    return (sender, (x, y), winner if has_winner else None, bid, timestamp, order, bool(has_bundle), cells,
            bool(removed))


class Hipc(mrtb.Allocator):
    @classmethod
    def resolve_params(cls, params):
        for k in params:
            if k not in ("max_candidate_cells", "hipc_stall_recovery"):
                raise ValueError(f"params.{k}: unknown (known: max_candidate_cells, hipc_stall_recovery)")
        out = {"hipc_stall_recovery": params.get("hipc_stall_recovery", "mark_peers")}
        if out["hipc_stall_recovery"] not in ("mark_peers", "reset_only"):
            raise ValueError("params.hipc_stall_recovery: must be mark_peers or reset_only "
                             f"(got '{out['hipc_stall_recovery']}')")
        if "max_candidate_cells" in params:
            v = params["max_candidate_cells"]
            if not v.isdigit() or int(v) < 1:
                raise ValueError(f"params.max_candidate_cells: must be an integer >= 1 (got '{v}')")
            out["max_candidate_cells"] = str(int(v))
        return out

    def __init__(self, params, bundle_length):
        super().__init__(params, bundle_length)
        if bundle_length < 1:
            raise ValueError("HIPC bundle_length must be >= 1")
        self.B = bundle_length
        self.max_candidates = int(params["max_candidate_cells"]) if "max_candidate_cells" in params else None
        self.mark_peers = params.get("hipc_stall_recovery", "mark_peers") == "mark_peers"
        self.init = False

    # ------------------------------------------------------------ state

    def ensure(self, robot):
        if self.init:
            return
        self.init = True
        self.rid = robot.rid
        self.n = max(robot.robot_count, robot.rid + 1)
        self.side = robot.grid_side
        # consensus table per cell (absent = winner none, NO_BID, NO_TIME)
        self.winner, self.bid, self.time = {}, {}, {}
        self.touched, self.touched_set = [], set()  # cells that may hold a winner
        self.path = []
        self.bid_counter = 0
        self.pending_snapshot = False
        self.last_sent = None
        self.pending_release = set()
        self.last_collision_active = False
        self.bad_count = [0] * self.n
        self.predicted_first = [None] * self.n
        self.seen = [None] * self.n  # a peer's last seen bundle: ("cells", cells) or ("cell", cell, order)

    def in_bounds(self, c):
        return 0 <= c[0] < self.side and 0 <= c[1] < self.side

    def w(self, c):
        return self.winner.get(c, NONE)

    def clear_entry(self, c):
        self.winner.pop(c, None)
        self.bid.pop(c, None)
        self.time.pop(c, None)

    def set_entry(self, c, w, b, t):
        if w == NONE:
            self.winner.pop(c, None)
        else:
            self.winner[c] = w
        self.bid[c] = b
        self.time[c] = t

    def touch(self, c):
        if c not in self.touched_set:
            self.touched_set.add(c)
            self.touched.append(c)

    def won_by_me(self, c):
        return self.winner.get(c, NONE) == self.rid

    def repair(self, robot):
        # suffix release from the first invalid / not-won-by-me path cell
        for i, c in enumerate(self.path):
            if not robot.valid_task(c) or not self.won_by_me(c):
                self.truncate_from(i)
                return

    def truncate_from(self, i):
        if i >= len(self.path):
            return
        for c in self.path[i:]:
            self.pending_release.add(c)
            if self.won_by_me(c):
                self.clear_entry(c)
        del self.path[i:]
        self.pending_snapshot = True

    def can_claim(self, c, bid):
        w = self.w(c)
        if w == NONE or w == self.rid:
            return True
        b = self.bid.get(c, NO_BID)
        if bid > b + EPS:
            return True
        if abs(bid - b) <= EPS:
            return self.rid < w
        return False

    def sync_goal(self, robot):
        if robot.current_goal is not None and not self.path:
            robot.clear_current_goal()

    # ------------------------------------------------------------ choose_goal

    def choose_goal(self, robot):
        self.ensure(robot)
        # 1. clear every table entry that is invalid for me, then repair
        for c in self.touched:
            if c in self.winner and not robot.valid_task(c):
                self.clear_entry(c)
        self.repair(robot)
        # 2. collision trigger (rising edge): release the whole path, not added to the pending releases
        active = robot.collision_avoidance_active
        fired = active and not self.last_collision_active
        self.last_collision_active = active
        if fired and self.path:
            for c in self.path:
                if self.won_by_me(c):
                    self.clear_entry(c)
            self.path = []
            self.pending_snapshot = True
        # 3. repair, 4. build
        self.repair(robot)
        self.build(robot)
        return self.path[0] if self.path else None

    def build(self, robot):
        pos = robot.pos
        # candidates: valid task cells sorted by (-p, |c - pos|, cell); every one is active, so p = 1
        cand = sorted(robot.valid_tasks(), key=lambda c: (manhattan(c, pos), c))
        if self.max_candidates is not None and self.max_candidates < len(cand):
            cand = cand[:self.max_candidates]
        n, rid, B = self.n, self.rid, self.B
        # team: me plus every known peer with bad_count < limit, at its reported cell
        in_team = [False] * n
        endpoint = [None] * n
        plan = [[] for _ in range(n)]
        for r in range(n):
            if r == rid:
                in_team[r], endpoint[r] = True, pos
            else:
                p = robot.peer(r) if r < robot.robot_count else None
                if p is not None and self.bad_count[r] < BAD_PRED_LIMIT:
                    in_team[r], endpoint[r] = True, p
        team = [r for r in range(n) if in_team[r]]
        # greedy team allocation: at most one step per candidate, whatever the bound
        assigned = set()
        winner, bid = self.winner, self.bid
        for _ in range(max(1, len(team) * B)):
            best_r, best_c, best_s = NONE, None, NO_BID
            for r in team:
                if len(plan[r]) >= B:
                    continue
                ref = endpoint[r]
                for c in cand:
                    if c in assigned:
                        continue
                    w = winner.get(c, NONE)
                    if w != NONE and (w < 0 or w >= n or not in_team[w]):
                        continue  # outsider claim
                    score = REWARD_FACTOR - float(abs(c[0] - ref[0]) + abs(c[1] - ref[1]))
                    if w != NONE and w != r and score < bid.get(c, NO_BID) - EPS:
                        continue  # stronger known bidder
                    if best_r == NONE or score > best_s + EPS:
                        better = True
                    elif abs(score - best_s) <= EPS:
                        better = r < best_r if r != best_r else c < best_c
                    else:
                        better = False
                    if better:
                        best_r, best_c, best_s = r, c, score
            if best_r == NONE:
                break
            plan[best_r].append(best_c)
            endpoint[best_r] = best_c
            assigned.add(best_c)
        # predictions replace the previous ones completely
        for r in range(n):
            self.predicted_first[r] = plan[r][0] if r != rid and in_team[r] and plan[r] else None
        self.replace_if_changed(robot, plan[rid][:B])

    def replace_if_changed(self, robot, fresh):
        if fresh == self.path:
            return
        for c in self.path:
            if c not in fresh:
                self.pending_release.add(c)
        for c in self.path:
            if self.won_by_me(c):
                self.clear_entry(c)
        self.path = []
        last = robot.pos  # end of the claimed prefix
        for c in fresh:
            if not robot.valid_task(c):
                continue
            bid = REWARD_FACTOR - max(0.0, float(manhattan(last, c)))
            if not self.can_claim(c, bid):
                continue
            self.touch(c)
            self.bid_counter += 1
            self.set_entry(c, self.rid, bid, float(self.bid_counter))
            self.path.append(c)
            last = c
        self.pending_snapshot = True

    # ------------------------------------------------------------ outbound

    def outbound(self, robot):
        self.ensure(robot)
        if not self.pending_snapshot:
            return
        sig = [(c, self.bid.get(c, NO_BID), self.time.get(c, NO_TIME)) for c in self.path]
        if self.last_sent is not None and self.last_sent == sig and not self.pending_release:
            self.pending_snapshot = False
            return
        if not self.path:
            for c in sorted(self.pending_release):  # (x, y) order
                self.bid_counter += 1
                robot.publish(mrtb.HIPC_ENTRY,
                              encode(self.rid, c, None, NO_BID, float(self.bid_counter), -1, True, [], True))
        else:
            for k, c in enumerate(self.path):
                if not self.won_by_me(c):
                    continue
                robot.publish(mrtb.HIPC_ENTRY,
                              encode(self.rid, c, self.rid, self.bid[c], self.time[c], k, True, self.path, False))
        self.pending_snapshot = False
        self.last_sent = sig
        self.pending_release.clear()

    # ------------------------------------------------------------ receive

    def update_prediction_quality(self, sender, cell, order, has_bundle, cells):
        if sender == self.rid or sender < 0 or sender >= self.n:
            return
        list_nonempty = has_bundle and bool(cells)
        if list_nonempty:
            actual, sig = cells[0], ("cells", cells)
        elif order == 0:
            actual, sig = cell, ("cell", cell, order)
        else:
            return
        if self.seen[sender] == sig:
            return
        self.seen[sender] = sig
        pred = self.predicted_first[sender]
        if pred is None:
            return
        if manhattan(pred, actual) <= PREDICTION_TOLERANCE_CELLS:
            self.bad_count[sender] = max(0, self.bad_count[sender] - 1)
        else:
            self.bad_count[sender] += 1

    def receive(self, robot, message):
        if message.category != mrtb.HIPC_ENTRY:
            return
        _, c, w_in, b_in, t_in, order, has_bundle, cells, removed = decode(message.data)
        # the shell's receive filter of the built-in allocation messages
        if not robot.is_active(c) and not removed:
            return
        self.ensure(robot)
        sender = message.sender
        self.update_prediction_quality(sender, c, order, has_bundle, cells)
        # merge: drop the sender's claims that are not in its bundle list
        if has_bundle:
            for t in self.touched:
                if self.winner.get(t, NONE) == sender and t not in cells:
                    self.clear_entry(t)
        if not self.in_bounds(c):
            return
        if not robot.valid_task(c):
            self.clear_entry(c)
            self.repair(robot)
            self.sync_goal(robot)
            return
        w_loc = self.w(c)
        b_loc = self.bid.get(c, NO_BID)
        t_loc = self.time.get(c, NO_TIME)
        w_in = NONE if w_in is None else w_in
        if w_in != NONE and w_in == sender and w_loc == sender:
            update = t_in >= t_loc - EPS
        elif b_in > b_loc + EPS:
            update = True
        elif abs(b_in - b_loc) <= EPS:
            update = w_loc == NONE or (w_in != NONE and w_in < w_loc)
        else:
            update = False
        if update:
            if w_in != NONE:
                self.touch(c)
            self.set_entry(c, w_in, b_in, t_in)
        self.repair(robot)
        self.sync_goal(robot)

    # ------------------------------------------------------------ stall recovery

    def recover_stalled(self, robot):
        self.ensure(robot)
        if self.mark_peers:
            for p in range(min(robot.robot_count, self.n)):
                if p != self.rid and robot.peer(p) is not None:
                    self.bad_count[p] = max(self.bad_count[p], BAD_PRED_LIMIT)
        # bad counts, pending releases and last_collision_active survive
        self.winner, self.bid, self.time = {}, {}, {}
        self.touched, self.touched_set = [], set()
        self.path = []
        self.bid_counter = 0
        self.pending_snapshot = False
        self.last_sent = None
        self.predicted_first = [None] * self.n
        self.seen = [None] * self.n
        return True
