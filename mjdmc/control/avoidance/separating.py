"""The separating rule (ours, `[avoidance] method = "separating"`): one plane per pair and horizon step.

Every agent broadcasts its plan (`Inbox.prediction`: its previous plan
shifted to this step, `mjdmc.control.multiagent.team`).  Agent i, with plan
P_i, for every agent j it knows of within `avoidance.sensing_range` and
every constrained horizon step k, keeps its predicted position on its side
of the plane through the midpoint of the two plans,

    n_k . y_hat_i(k) >= n_k . m_k + b_k,   n_k = (P_i(k) - P_j(k)) / |P_i(k) - P_j(k)|,
                                           m_k = (P_i(k) + P_j(k)) / 2,

and j, from the same two plans, the mirror row (-n_k, the same m_k and b_k):
if both hold, |y_hat_i(k) - y_hat_j(k)| >= 2 b_k >= 2 r_s (the Buffered
Voronoi Cell of Zhou et al. 2017, here at every step of the horizon and
between the previous plans instead of the positions, as the DMPC of Luis et
al. 2020 compares predicted trajectories).  The constrained steps are the
whole horizon (`params.steps` = 0; or the first K steps), sampled at
growing spacing (`sampled_steps(K, params.step_growth)`: 27 of 180 steps),
and, on demand as in Luis et al. 2020, only for pairs whose plans come
within 2 (r_s + margin) + `params.conflict` of each other somewhere.  A
plan that arrives late (a delayed message, or the last one kept while
newer ones are lost: `[communication]`) is read at the same times as the
agent's own, from its time stamp: a plan sent a control periods ago is read
a steps further on (its last step beyond its end), and the agent pairs it
with its own plan sent at the same stamp, read the same way (kept for
`params.sync_periods` periods, 20; older messages meet its current plan):
two agents that hold each other's messages of one stamp pose their halves on
one plane, as with fresh messages, however late the messages are.

Each agent's half of a plane is posed for a radius r_s + reserve
(`params.reserve`, 0.1 m; everywhere r_s appears below): the room an agent
keeps for landing off its own plan, by gusts, sensor noise or estimation
error, so that where both plans sit on the floor of their buffers the pair
still keeps 2 r_s when each lands up to `reserve` off its plan.  Optionally
the reserve grows with how far the agent does land off its plan:
`params.reserve_gain` g adds g times a decaying peak (time constant
`params.reserve_window`, 2 s) of |position - the agent's plan for this
step| (0 by default; docs/avoidance.md compares it with the fixed reserve).

Drift (`params.drift_steps` K, 0 = off, the default; `params.drift_window`,
0.5 s): each agent's own rows hold on y_hat_i(k) + min(k, K) d_i instead of
y_hat_i(k), d_i a moving average (time constant `drift_window`) of where the
agent lands against its plan per control step.  Under wind and gusts an agent
keeps landing off its plan in the same direction (docs/avoidance.md, "Drift"), which
the DMC's constant correction (4.14) does not carry along the horizon; the
drift term extrapolates it over the first K steps, so that the agent keeps
its own side of each plane where it will really be.  Each row's lower bound
drops by n_k . d_i min(k, K) (the neighbours' plans are not changed: each
agent keeps its own half).

The buffer splits the margin (`params.margin`, above r_s) so that the two
plans satisfy their rows where they can, above a floor that tightens along
the horizon (constraint tightening, as in robust MPC):

    b_k = max(r_s + f_k, min(r_s + margin, n_k . (P_i(k) - m_k))),   f_k = min(margin / 2, t (k - 1)),

t = `params.tightening` (1 mm per step): the shifted previous plan keeps
its rows wherever it lies in the margin, and where it lies on the floor the
one-step prediction error (up to t per agent) is what the floor gives back
from step k + 1 to step k, so the next positions keep r_s despite it and the
DMC's systematic prediction errors (its step responses end at 95 % of their
final value at n_p) do not wear the pair down to 2 r_s.  Where the plans
are closer than that, the DMC's kernel softens the rows (the least uniform
relaxation, counted in `softened_problems`), never drops them; each row is scaled
by `params.stiffness`^(1 - f_k / margin) (100 at the first step, 10 from the
51st on), so that such a relaxation s moves the next positions by s / 100
[m] and the far steps, where packed plans conflict, by s / 10 (an exact
penalty weighted towards the present).  For every sphere
obstacle (centre c, radius R) whose surface is within the sensing range of
the agent and comes within r_s + margin + conflict of its plan: n_k .
y_hat_i(k) >= n_k . c + R + b_k with n_k the direction from c to P_i(k),
the tangent plane at the point of the sphere closest to the plan, b_k by
the same rule from the plan's clearance.  A sphere that moves
(`Knowledge.moving`, known within the sensing range) poses the same rows
with c its predicted centre at each step, c + v k delta from the measured
centre and velocity.  Every row is linear in the
stacked moves (du_x, du_y, du_z): one problem of 3 n_u variables per agent.

Deadlocks.  A pair whose agents are within 2 (r_s + margin) + `deadlock_band`
of each other and whose plans both move less than `deadlock_speed` over
their first second for `deadlock_time` seconds is deadlocked; its planes
are then turned by `deadlock_angle` for `deadlock_hold` seconds,

    n_k -> cos(angle) n_k + sin(angle) t_k,   t_k = a_k x n_k / |a_k x n_k|,   a_k = z + 0.1 n_z^2 x,

for i, and -n_k -> -(that) for j (t is odd in n: the same plane, so the pair
stays separated).  For a horizontal normal this is the turn about the
world's z axis: both agents pass on their right.  A tilted normal turns by
the whole angle too, towards the horizontal direction z x n (a turn about z
would move it by the angle times its horizontal part, and a plane between
two agents one above the other not at all: the deadlock of an agent under a
parked one).  Every field of directions on the sphere vanishes somewhere;
the x term puts that zero at n ~ (0.1, 0, 1) / |..| rather than at the
vertical of stacked agents.  Where the plans are too close for the angle,
the turn is the largest that keeps both plans r_s from the turned plane:
cos(angle) >= 2 r_s / |P_i(k) - P_j(k)|.  Both agents of a pair decide it from the same data
(their positions and plans), so they turn together; each deadlock is
counted once (by the agent with the lower index).  The rule assumes
formation slots more than that distance apart (two agents parked at close
slots would look deadlocked).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjdmc.bounds import MAX_MAGNITUDE
from mjdmc.control.avoidance.rules import Knowledge, OutputRows, RuleContext, register_avoidance_rule, sampled_steps
from mjdmc.control.avoidance.stamped import StampedHistory
from mjdmc.errors import ConfigError

#: the rule's parameters (`[avoidance.params]`) and their defaults (docs/avoidance.md)
DEFAULTS = {"steps": 0, "step_growth": 0.2, "margin": 0.1, "tightening": 0.001, "conflict": 2.0, "stiffness": 100.0,
            "reserve": 0.1, "reserve_gain": 0.0, "reserve_window": 2.0, "drift_steps": 0, "drift_window": 0.5,
            "deadlock_time": 2.0, "deadlock_speed": 0.2, "deadlock_band": 0.3, "deadlock_angle": 25.0,
            "deadlock_hold": 8.0, "sync_periods": 20}


#: what `method = "separating"` sets wherever the scenario does not (docs/avoidance.md, "What the method
#: sets"): rotor forces that keep the torques at low thrust, the tilt rows, and the agents within range
IMPLIED = {"physics.mixer": "attitude", "control.tilt_limit": 0.3, "avoidance.neighbours": "range"}
#: and, for a formation found by consensus (not absolute goals), consensus on information states: the
#: desired positions (4.3) of the agents' own positions can settle where the rule's planes jam them
IMPLIED_CONSENSUS = {"control.consensus": "information_state"}


def separating_defaults(tree: dict) -> dict:
    """The settings the rule implies for the scenario tree: `IMPLIED`, and `IMPLIED_CONSENSUS` unless its
    formation is absolute goals."""
    consensus = tree.get("formation", {}).get("shape", "ring") != "goals"
    return {**IMPLIED, **(IMPLIED_CONSENSUS if consensus else {})}


def check_separating(config, n_agents: int) -> None:
    """One-line `ConfigError` naming `avoidance.params.<key>` for a parameter the rule cannot use."""
    params = config.params
    unknown = sorted(set(params) - set(DEFAULTS))
    if unknown:
        raise ConfigError(f"avoidance.params.{unknown[0]}: unknown key (expected one of {sorted(DEFAULTS)})")
    for key, value in params.items():
        number = isinstance(value, (int, float)) and not isinstance(value, bool) and abs(value) <= MAX_MAGNITUDE
        if key == "steps":
            if not (isinstance(value, int) and not isinstance(value, bool) and value >= 0):
                raise ConfigError(f"avoidance.params.steps: expected an integer >= 0 (0: the whole horizon), "
                                  f"got {value!r}")
        elif key in ("drift_steps", "sync_periods"):
            if not (isinstance(value, int) and not isinstance(value, bool) and value >= 0):
                if key == "sync_periods":
                    raise ConfigError(f"avoidance.params.sync_periods: expected an integer >= 0 (0: pair late "
                                      f"plans with the agent's current plan), got {value!r}")
                raise ConfigError(f"avoidance.params.drift_steps: expected an integer >= 0 (0: no drift term), "
                                  f"got {value!r}")
        elif key == "stiffness":
            if not (number and value >= 1):
                raise ConfigError(f"avoidance.params.stiffness: expected a number in [1, {MAX_MAGNITUDE:g}], got "
                                  f"{value!r}")
        elif key == "deadlock_angle":
            if not (number and 0 <= value < 90):
                raise ConfigError(f"avoidance.params.deadlock_angle: expected degrees in [0, 90), got {value!r}")
        elif not (number and value >= 0):
            raise ConfigError(f"avoidance.params.{key}: expected a number in [0, {MAX_MAGNITUDE:g}], got {value!r}")


def _buffer(along: np.ndarray, r_s, margin: float, floor: np.ndarray) -> np.ndarray:
    """b = max(r_s + floor(k), min(r_s + margin, along)): the plan's own clearance `along` (E, K) [m]
    where it lies in the margin (so the shifted previous plan stays feasible), never below the
    tightened floor r_s + floor(k) (K,); r_s [m] a number or (E, 1) (the radius plus a reserve)."""
    return np.maximum(r_s + floor, np.minimum(r_s + margin, along))


class Separating:
    """Planes between the agents' plans and tangent planes to the obstacles, at the sampled horizon steps."""

    wants_predictions = True
    #: the tilt rows ten times stiffer than the DMC's default: a relaxation s moves the tilt bound by
    #: s / 10000 rad against the planes' s / 100 to s / 10 m (docs/avoidance.md, "Under delay, loss, noise
    #: and wind": the tilt of the disturbed swaps)
    tilt_stiffness = 10000.0

    def __init__(self, config, context: RuleContext):
        p = {**DEFAULTS, **config.params}
        self.r_s, self.range = config.safety_radius, config.sensing_range
        self.margin, self.conflict = float(p["margin"]), float(p["conflict"])
        window = int(p["steps"]) or context.horizon
        self.steps = sampled_steps(min(window, context.horizon), float(p["step_growth"]))  # 1-based
        # the floor tightens by `tightening` per step up to half the margin (constraint tightening: what one
        # step's prediction error takes from the shifted plan, the next step's floor gives back)
        self.floor = np.minimum(0.5 * self.margin, float(p["tightening"]) * (self.steps - 1))
        # each row scaled by stiffness^(1 - floor / margin) (100 at the first step, 10 from the 51st on):
        # where rows conflict, the kernel's least uniform relaxation s relaxes the next positions by s / 100
        # [m] and the far steps by s / 10
        self.stiffness = float(p["stiffness"]) ** (1.0 - self.floor / max(self.margin, 1e-12))
        self.dt = context.sample_time
        # the reserve added to r_s in an agent's own half of every plane: fixed, plus `reserve_gain` times a
        # decaying peak (time constant `reserve_window`) of how far the agent lands from its own plan per step
        self.reserve, self.reserve_gain = float(p["reserve"]), float(p["reserve_gain"])
        self.decay = float(np.exp(-self.dt / max(float(p["reserve_window"]), 1e-12)))
        self.deviation = np.zeros(context.n_agents)  # [m] the decaying peak per agent
        # the drift (a moving average of where the agent lands against its plan, per step) that the rows add
        # to the agent's own prediction, extrapolated over up to `drift_steps` steps (0: none)
        self.drift_steps = int(p["drift_steps"])
        self.drift_decay = float(np.exp(-self.dt / max(float(p["drift_window"]), 1e-12)))
        self.drift = np.zeros((context.n_agents, 3))
        self.planned_next = np.full((context.n_agents, 3), np.nan)  # [m] each agent's plan for the next step
        # each agent's own plans of the last `sync_periods` control periods, by period (a ring), so that a
        # neighbour's plan sent a periods ago is paired with the agent's own plan sent at the same time
        self.sync = int(p["sync_periods"])
        self.history = StampedHistory(context.n_agents, self.sync, self.dt, (3, context.horizon))
        self.deadlock_time, self.deadlock_hold = float(p["deadlock_time"]), float(p["deadlock_hold"])
        self.close = 2 * (self.r_s + self.margin) + float(p["deadlock_band"])
        # the plans' motion over their first second (the sampled steps up to 1 s) tells a deadlock
        self.probe = int(np.flatnonzero(self.steps * self.dt <= 1.0 + 1e-9)[-1])
        self.slow = float(p["deadlock_speed"]) * max(self.steps[self.probe] - 1, 1) * self.dt  # [m]
        self.angle = np.radians(float(p["deadlock_angle"]))
        n = context.n_agents
        self.stuck = np.zeros((n, n))  # [s] how long pair (i, j) has looked deadlocked (kept by i)
        self.turned = np.zeros((n, n))  # [s] how long pair (i, j)'s planes stay turned (kept by i)

    def rows(self, knowledge: Knowledge) -> OutputRows:
        plan = knowledge.prediction if knowledge.plan is None else knowledge.plan
        own = plan[:, :, self.steps - 1]
        landed = self._landed(knowledge, plan) if self.reserve_gain != 0.0 or self.drift_steps > 0 else None
        radius = self.r_s + self._reserve(knowledge, landed)  # (A,) [m] r_s + each agent's reserve
        period = self.history.period_of(knowledge.time)
        self.history.record(period, knowledge.agents, plan)
        pairs, deadlocks = self._pair_rows(knowledge, own, radius, period)
        rows = OutputRows.concatenate([pairs, self._obstacle_rows(knowledge, own, radius)])
        lower = rows.lower
        if self.drift_steps > 0:
            agents = knowledge.agents
            self.drift[agents] = self.drift_decay * self.drift[agents] + (1 - self.drift_decay) * landed
            shift = self.drift[agents[rows.agent]] * np.minimum(rows.first, self.drift_steps)[:, None]  # (R, 3)
            lower = lower - np.sum(rows.weights * shift, axis=1)  # rows on y_hat + drift
        return OutputRows(rows.agent, rows.weights, rows.first, rows.last, lower, rows.upper, deadlocks)

    def _landed(self, knowledge: Knowledge, plan: np.ndarray) -> np.ndarray:
        """(A, 3) [m] where each agent of `knowledge` is against its plan for this step (0 before its first
        plan); keeps this step's plans for the next call."""
        agents = knowledge.agents
        landed = np.nan_to_num(knowledge.position - self.planned_next[agents], nan=0.0)
        self.planned_next[agents] = plan[:, :, 0]
        return landed

    def _reserve(self, knowledge: Knowledge, landed: np.ndarray | None) -> np.ndarray:
        """(A,) the reserve [m] of each agent of `knowledge`, from where they landed against their plans."""
        if self.reserve_gain == 0.0:
            return np.full(knowledge.size, self.reserve)
        agents = knowledge.agents
        deviation = np.sqrt(np.sum(landed * landed, axis=1))
        self.deviation[agents] = np.maximum(deviation, self.decay * self.deviation[agents])
        return self.reserve + self.reserve_gain * self.deviation[agents]

    def _pair_rows(self, knowledge: Knowledge, own: np.ndarray, radius: np.ndarray,
                   period: int) -> tuple[OutputRows, np.ndarray]:
        """The planes of every (agent, sender) message within range, and the deadlocks detected (`period`:
        this control step's index, time / sample time)."""
        inbox, agents, steps = knowledge.inbox, knowledge.agents, self.steps
        if inbox.prediction is None and len(inbox) == 0:  # nothing heard yet (a delaying channel)
            inbox = dataclasses.replace(inbox, prediction=np.zeros((0, 3, knowledge.prediction.shape[2])))
        K = len(steps)
        gap_now = knowledge.position[inbox.receiver] - inbox.position
        distance = np.sqrt(gap_now[:, 0] ** 2 + gap_now[:, 1] ** 2 + gap_now[:, 2] ** 2)
        near = distance <= self.range
        e = np.flatnonzero(near)
        receiver, sender = inbox.receiver[e], inbox.sender[e]
        i = agents[receiver]
        theirs = _aligned(inbox.prediction, inbox.plan_index(e), inbox.stamp[e], knowledge.time, self.dt, steps)
        mine = self._own_at_stamps(own[receiver], i, inbox.stamp[e], knowledge.time, period)
        deadlocks = self._update_deadlocks(knowledge.agents, receiver, sender, distance[e], mine, theirs)
        gap = mine - theirs
        length = np.sqrt(_dot3(gap, gap))  # (E, K)
        # on demand (Luis et al. 2020): only pairs whose plans come within the conflict distance
        conflict = np.flatnonzero(length.min(axis=1) <= 2 * (self.r_s + self.margin) + self.conflict
                                  + 2 * (radius[receiver] - self.r_s))  # (the reserves; this rounding flew the docs)
        e, receiver, sender, i = e[conflict], receiver[conflict], sender[conflict], i[conflict]
        mine, theirs, gap, length = mine[conflict], theirs[conflict], gap[conflict], length[conflict]
        fallback = _fallback_direction(gap_now[e], i, sender)  # where the two plans meet
        normal = np.where(length[:, None] > 0, gap / np.where(length > 0, length, 1.0)[:, None],
                          fallback[:, :, None])
        turned = np.flatnonzero(self.turned[i, sender] > 0)
        if len(turned):
            normal[turned] = self._turn(normal[turned], length[turned])
        midpoint = 0.5 * (mine + theirs)
        along = 0.5 * _dot3(normal, gap)  # n . (P_i - m)
        bound = _dot3(normal, midpoint) + _buffer(along, radius[receiver][:, None], self.margin, self.floor)
        E = len(e)
        weights = (normal * self.stiffness).transpose(0, 2, 1).reshape(E * K, 3)
        step = np.tile(steps, E)
        rows = OutputRows(np.repeat(receiver, K), weights, step, step, (bound * self.stiffness).reshape(-1),
                          np.full(E * K, np.inf))
        return rows, deadlocks

    def _own_at_stamps(self, own: np.ndarray, i: np.ndarray, stamps: np.ndarray, now: float,
                       period: int) -> np.ndarray:
        """(E, 3, K) agent i's own plan for each message: the plan i sent at the message's stamp, read at
        the same times as the message's (`_aligned`), where i still holds it (a message at most
        `sync_periods` - 1 periods old); else i's current plan `own` (E, 3, K).  Both agents of a pair
        that hold each other's messages of one stamp then pose their rows on the same plane."""
        if not self.sync or len(i) == 0:
            return own
        late, slot, age = self.history.held(i, stamps, now, period)
        if len(late) == 0:
            return own
        mine = own.copy()
        plans = self.history.values
        index = np.minimum(self.steps[None, :] - 1 + age[:, None], plans.shape[3] - 1)  # (L, K)
        mine[late] = plans[slot[:, None], i[late][:, None], :, index].transpose(0, 2, 1)
        return mine

    def _turn(self, normal: np.ndarray, length: np.ndarray) -> np.ndarray:
        """The normals (E, 3, K) of deadlocked pairs whose plans are `length` (E, K) [m] apart, turned
        towards t = a x n / |a x n| (a = z + 0.1 n_z^2 x) by the largest angle up to `deadlock_angle`
        that keeps both plans on their sides with at least r_s: n' . (P_i - m) = |P_i - P_j| / 2 cos
        angle >= r_s."""
        cos = np.maximum(np.cos(self.angle), np.minimum(2 * self.r_s / np.maximum(length, 1e-12), 1.0))
        return _turn_towards_right(normal, cos, np.sqrt(np.maximum(1.0 - cos * cos, 0.0)))

    def _update_deadlocks(self, agents: np.ndarray, rows: np.ndarray, j: np.ndarray, distance: np.ndarray,
                          mine: np.ndarray, theirs: np.ndarray) -> np.ndarray:
        """Advance the deadlock clocks of the E pairs (agents[rows], j) within range, their distance (E,)
        [m] and plans (E, 3, K); returns (A,) the new deadlocks per agent."""
        i = agents[rows]
        k = self.probe
        step_i, step_j = mine[:, :, k] - mine[:, :, 0], theirs[:, :, k] - theirs[:, :, 0]  # (E, 3)
        moved_i = np.sqrt(step_i[:, 0] * step_i[:, 0] + step_i[:, 1] * step_i[:, 1] + step_i[:, 2] * step_i[:, 2])
        moved_j = np.sqrt(step_j[:, 0] * step_j[:, 0] + step_j[:, 1] * step_j[:, 1] + step_j[:, 2] * step_j[:, 2])
        stuck = (distance <= self.close) & (moved_i <= self.slow) & (moved_j <= self.slow)
        clock = np.zeros((len(agents), self.stuck.shape[1]))  # pairs out of range or not stuck restart at 0
        clock[rows, j] = np.where(stuck, self.stuck[i, j] + self.dt, 0.0)
        self.turned[agents] = np.maximum(self.turned[agents] - self.dt, 0.0)
        start = (clock[rows, j] >= self.deadlock_time - 1e-9) & (self.turned[i, j] == 0)
        self.turned[i[start], j[start]] = self.deadlock_hold
        clock[rows[start], j[start]] = 0.0
        self.stuck[agents] = clock
        counted = np.zeros(len(agents), dtype=int)
        np.add.at(counted, rows[start & (i < j)], 1)
        return counted

    def _obstacle_rows(self, knowledge: Knowledge, own: np.ndarray, radius: np.ndarray) -> OutputRows:
        """Tangent planes to every sphere whose surface is within range, at the point nearest the plan: the
        static spheres, and those that move at their predicted centres c + v k delta."""
        centers, radii = knowledge.obstacle_centers, knowledge.obstacle_radii
        parts = []
        if len(radii):
            clearance = np.sqrt(np.sum((knowledge.position[:, None] - centers[None]) ** 2, axis=2)) - radii  # (A, M)
            agent, obstacle = np.nonzero(clearance <= self.range)
            parts.append(self._sphere_rows(agent, centers[obstacle][:, :, None], radii[obstacle], own, radius))
        moving = knowledge.moving
        if moving is not None and len(moving.radii):
            agent, sphere = np.nonzero(moving.known)
            ahead = moving.predicted(agent, sphere, self.steps * self.dt)  # (F, 3, K)
            parts.append(self._sphere_rows(agent, ahead, moving.radii[sphere], own, radius))
        return OutputRows.concatenate(parts)

    def _sphere_rows(self, agent: np.ndarray, center: np.ndarray, r: np.ndarray, own: np.ndarray,
                     radius: np.ndarray) -> OutputRows:
        """The rows of F (agent, sphere) pairs: the sphere's centre at the constrained steps (F, 3, K) (or
        (F, 3, 1): where it stays) [m], its radius (F,) [m]; rows only for the pairs whose plans come
        within r_s + reserve + margin + conflict of the surface (on demand, as for pairs)."""
        steps = self.steps
        gap = own[agent] - center  # (F, 3, K)
        length = np.sqrt(np.sum(gap * gap, axis=1))
        reach = radius[agent]  # (F,) r_s + the agent's reserve
        near = np.flatnonzero((length - r[:, None]).min(axis=1) <= reach + self.margin + self.conflict)
        agent, center, gap, length, reach, r = agent[near], center[near], gap[near], length[near], reach[near], r[near]
        up = np.array([0.0, 0.0, 1.0])
        normal = np.where(length[:, None] > 0, gap / np.where(length > 0, length, 1.0)[:, None], up[None, :, None])
        surface = np.sum(normal * center, axis=1) + r[:, None]
        bound = surface + _buffer(length - r[:, None], reach[:, None], self.margin, self.floor)
        F = len(agent)
        K = len(steps)
        step = np.tile(steps, F)
        return OutputRows(np.repeat(agent, K), (normal * self.stiffness).transpose(0, 2, 1).reshape(F * K, 3), step,
                          step, (bound * self.stiffness).reshape(-1), np.full(F * K, np.inf))


def _dot3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(E, K) the dot products over axis 1 of (E, 3, K) arrays, added in np.sum's order (x + y) + z
    without its reduction machinery (bit for bit np.sum(a * b, axis=1))."""
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]


def _aligned(all_plans: np.ndarray, which: np.ndarray, stamps: np.ndarray, now: float, dt: float,
             steps: np.ndarray) -> np.ndarray:
    """(E, 3, K) the received plans all_plans[which] (E, 3, n_p) (`which`: the messages' rows of the
    inbox's plans, `Inbox.plan_index`) at the times now + k dt of the 1-based `steps` (K,) (only those
    steps are copied out of the inbox).

    A plan sent at `stamp` holds the positions at stamp + (q + 1) dt (q = 0 .. n_p - 1); one that is
    a periods old (a delayed message, or the last one kept after losses) is read a steps further
    on, and past its end at its last step (where the plan has settled).  Fresh messages (a = 0)
    are read as they are."""
    age = np.maximum(np.rint((now - stamps) / dt).astype(int), 0)  # (E,) whole control periods
    if not age.any():
        return np.take(np.take(all_plans, steps - 1, axis=2), which, axis=0)  # (np.take, steps first: fastest)
    index = np.minimum(steps[None, :] - 1 + age[:, None], all_plans.shape[2] - 1)  # (E, K)
    return all_plans[which[:, None], :, index].transpose(0, 2, 1)


def _turn_towards_right(normal: np.ndarray, cos: np.ndarray, sin: np.ndarray) -> np.ndarray:
    """(E, 3, K) unit normals turned by the angles of cos, sin (E, K) towards t = a x n / |a x n|,
    a = z + 0.1 n_z^2 x (odd in n: the normals -n turn to minus the same; about z for a horizontal n)."""
    x, y, z = normal[:, 0], normal[:, 1], normal[:, 2]
    tipped = 0.1 * z * z  # a = (tipped, 0, 1)
    t = np.stack([-y, x - tipped * z, tipped * y], axis=1)  # a x n
    size = np.sqrt(t[:, 0] * t[:, 0] + t[:, 1] * t[:, 1] + t[:, 2] * t[:, 2])
    t = t / np.maximum(size, 1e-12)[:, None]
    return cos[:, None] * normal + sin[:, None] * t


def _fallback_direction(gap_now: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """(E, 3) unit normals for plans that meet: from j's position to i's, or +-x by index when they
    coincide too (i's normal is minus j's, as the pair's planes need)."""
    length = np.sqrt(np.sum(gap_now * gap_now, axis=1))
    by_index = np.zeros_like(gap_now)
    by_index[:, 0] = np.where(i < j, 1.0, -1.0)
    return np.where(length[:, None] > 0, gap_now / np.where(length > 0, length, 1.0)[:, None], by_index)


#: what the rule cannot fly without (docs/avoidance.md, "What the method needs"): its planes lie between
#: the agents' plans, which u_mpc(0) = 0 leaves without the state feedback's pull at the start, and its
#: rows hold on the predicted positions, free response included
REQUIRED = {"control.initial_input": ("hold", "its planes lie between the agents' plans, which u_mpc(0) = 0 "
                                              "leaves without the state feedback's pull at the start: "
                                              "docs/avoidance.md"),
            "avoidance.bound": ("prediction", "its rows hold on the predicted positions, free response included: "
                                              "docs/avoidance.md")}

register_avoidance_rule("separating", Separating, validate=check_separating, defaults=separating_defaults,
                        requires=REQUIRED)
