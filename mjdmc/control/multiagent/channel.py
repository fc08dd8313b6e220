"""The radio between what agents send and what they receive: delays, losses, range, message faults.

    [communication]
    delay = 0.1      # [s] a whole number of control periods (0: the same step, as without a channel)
    loss = 0.2       # probability that a message on one edge is lost
    burst = 1        # losses come in bursts of this many consecutive messages (1: independent)
    range = 20.0     # [m] messages between agents farther apart are not delivered (default: no limit)

A `Channel` sits between `Broadcasts` (what every agent sends at a control step) and each
receiver's `Inbox`, edge by edge of the adjacency (`Network`; a_ij = 1: i hears j).  Every edge
keeps the last message that reached it, and the receiver uses it, with its time stamp, until a
newer one arrives: a lost, out-of-range or unsent message leaves the older one in use.  The
same inbox serves consensus and the avoidance rule.

- **Delay**: a message sent at step k arrives at step k + delay / delta (before the receiver
  computes).
- **Loss**: per edge and message, seeded (numpy's default_rng([seed, CHANNEL_STREAM]), one
  draw per edge every step, so the losses do not depend on the engine or on other settings).
  A loss starts a burst of `burst` lost messages on that edge; a burst starts with probability
  loss / (burst (1 - loss) + loss), so that the fraction of lost messages is `loss`.
- **Range**: judged at sending, on the distance between the agents' true positions (the plant's,
  when the channel is given them; else the positions sent).
- **Faults** (`mjdmc.faults`): from a "silent" agent's fault time nothing it sends is delivered;
  a "frozen" agent keeps sending its last message before the fault (stamp included).
- An edge that has received nothing yet has no message: the receiver is, for consensus, an
  agent without that neighbour (an agent that has heard no one holds its start, as a root does).

With delay 0, no loss, no range and no message fault, every inbox equals the network's (tested).
Counts (`stats`): edge messages sent, delivered, lost, out of range, silenced; the age of the
message in use on each edge at each step (mean, max) and the edge-steps without one.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mjdmc.control.messages import Broadcasts, Inbox
from mjdmc.control.multiagent.network import Network
from mjdmc.errors import ConfigError
from mjdmc.faults import Fault, active, fault_times
from mjdmc.settings import INTEGER, NUMBER, check_fields, setting

CHANNEL_STREAM = 2  # the second entry of the seed sequence of the losses
SENSING_STREAM = 3  # the same for the channel of range-sensed avoidance messages (`DmcTeam.range_channel`)
MAX_DELAY_PERIODS = 10_000  # a bound on a typo, not a memory limit that matters before it


@dataclass(frozen=True)
class CommunicationConfig:
    """The scenario's `[communication]`: delay [s], loss (probability), burst [messages], range [m]
    (None: no limit)."""

    delay: float = setting(0.0, NUMBER, "the messages' delay", unit="s", range="[0, inf)",
                           rule=f"whole control periods, at most {MAX_DELAY_PERIODS}")
    loss: float = setting(0.0, NUMBER, "the probability that a message is lost (seeded)", range="[0, 1]")
    burst: int = setting(1, INTEGER, "consecutive messages lost per loss", range="[1, inf)")
    range: float | None = setting(None, NUMBER, "the radio's range (none: no limit)", unit="m", range="(0, inf)",
                                  magnitude=True)

    @property
    def ideal(self) -> bool:
        """Every message delivered at once (the network without a channel)."""
        return self.delay == 0 and self.loss == 0 and self.range is None

    def delay_periods(self, sample_time: float) -> int:
        return int(round(self.delay / sample_time))

    def validate(self, sample_time: float) -> None:
        """One-line `ConfigError` naming `communication.<key>`."""
        check_fields(self, "communication")
        k = self.delay / sample_time
        if abs(k - round(k)) > 1e-9 * max(1.0, k) or round(k) > MAX_DELAY_PERIODS:
            raise ConfigError(f"communication.delay: expected a whole number of control periods (control.sample_time "
                              f"= {sample_time} s), at most {MAX_DELAY_PERIODS}, got {self.delay} ({k:.4g} periods)")


@dataclass
class ChannelStats:
    """Edge messages over a run: sent, delivered, lost, out of range, silenced (a silent sender);
    age of the messages in use [s] (sum, count, max) and edge-steps without a message."""

    sent: int = 0
    delivered: int = 0
    lost: int = 0
    out_of_range: int = 0
    silenced: int = 0
    age_sum: float = 0.0
    age_count: int = 0
    age_max: float = 0.0
    missing: int = 0

    def summary(self) -> dict:
        return {"sent": self.sent, "delivered": self.delivered, "lost": self.lost, "out_of_range": self.out_of_range,
                "silenced": self.silenced, "age_mean_s": self.age_sum / self.age_count if self.age_count else None,
                "age_max_s": self.age_max if self.age_count else None, "edge_steps_without_message": self.missing}


class Channel:
    """Per-edge last received messages of a team (module docstring): `transmit` once per control step
    with what everyone sends, then `deliver` the inbox of any agents."""

    def __init__(self, network: Network, config: CommunicationConfig, sample_time: float, seed: int,
                 faults: tuple[Fault, ...] = (), true_positions: Callable[[], np.ndarray] | None = None,
                 stream: int = CHANNEL_STREAM):
        self.network, self.config = network, config
        n = len(network.degree)
        self.receiver, self.sender = network.edges(np.arange(n))  # every edge, by receiver then sender
        self.first = np.concatenate([[0], np.cumsum(network.degree)])
        self.delay = config.delay_periods(sample_time)
        self.true_positions = true_positions
        self.rng = np.random.default_rng([seed, stream])
        p, b = config.loss, config.burst
        self.burst_start = p / (b * (1 - p) + p) if p > 0 else 0.0
        self.silent_from = fault_times(faults, "silent", n)
        self.frozen_from = fault_times(faults, "frozen", n)
        self._frozen: Broadcasts | None = None  # the frozen agents' last messages before their faults
        self._queue: deque[tuple[Broadcasts, np.ndarray]] = deque()
        self._burst_left = np.zeros(len(self.sender), dtype=int)
        self.held: dict[str, np.ndarray | None] | None = None
        self.has = np.zeros(len(self.sender), dtype=bool)
        self.stats = ChannelStats()

    # -- sending ---------------------------------------------------------------------------------
    def _sender_faults(self, sent: Broadcasts) -> Broadcasts:
        """`sent` with every frozen agent's message replaced by its last one before its fault."""
        if not np.isfinite(self.frozen_from).any():
            return sent
        frozen = active(self.frozen_from, float(sent.stamp))
        # per agent, the newest message sent before its fault (at a fault at t = 0: the first)
        self._frozen = _merge(sent, sent, frozen) if self._frozen is None else _merge(self._frozen, sent, ~frozen)
        return _merge(sent, self._frozen, frozen) if frozen.any() else sent

    def transmit(self, sent: Broadcasts) -> None:
        """Send this step's messages; the ones due now (sent `delay` steps ago) reach their edges."""
        now = float(sent.stamp)  # this step's time [s] (a frozen agent's message keeps its own stamp)
        sent = self._sender_faults(sent)
        stats, s, r = self.stats, self.sender, self.receiver
        silent = active(self.silent_from, now)[s]
        ok = ~silent
        stats.silenced += int(silent.sum())
        stats.sent += int(ok.sum())
        if self.config.range is not None:
            where = sent.position if self.true_positions is None else self.true_positions()
            far = np.linalg.norm(where[s] - where[r], axis=1) > self.config.range
            stats.out_of_range += int((ok & far).sum())
            ok &= ~far
        if self.burst_start > 0:
            draw = self.rng.random(len(s))
            lost = self._burst_left > 0
            self._burst_left[lost] -= 1
            start = ~lost & (draw < self.burst_start)
            self._burst_left[start] = self.config.burst - 1
            lost |= start
            stats.lost += int((ok & lost).sum())
            ok &= ~lost
        self._queue.append((sent, ok))
        if len(self._queue) > self.delay:
            self._arrive(*self._queue.popleft())
        self._count_ages(now)

    def _arrive(self, message: Broadcasts, ok: np.ndarray) -> None:
        s = self.sender
        if self.held is None:
            self.held = {"position": np.zeros((len(s), 3)), "yaw": np.zeros(len(s)), "stamp": np.zeros(len(s)),
                         "information": None if message.information is None else
                         np.zeros((len(s),) + message.information.shape[1:]),
                         "prediction": None if message.prediction is None else
                         np.zeros((len(s),) + message.prediction.shape[1:])}
        e = np.flatnonzero(ok)
        held = self.held
        held["position"][e] = message.position[s[e]]
        held["yaw"][e] = message.yaw[s[e]]
        held["stamp"][e] = message.stamp if np.ndim(message.stamp) == 0 else message.stamp[s[e]]
        for key in ("information", "prediction"):
            if held[key] is not None:
                held[key][e] = getattr(message, key)[s[e]]
        self.has[e] = True
        self.stats.delivered += len(e)

    def _count_ages(self, now: float) -> None:
        stats = self.stats
        stats.missing += int((~self.has).sum())
        if self.held is not None and self.has.any():
            age = now - self.held["stamp"][self.has]
            stats.age_sum += float(age.sum())
            stats.age_count += len(age)
            stats.age_max = max(stats.age_max, float(age.max()))

    # -- receiving -------------------------------------------------------------------------------
    def deliver(self, receivers: np.ndarray) -> Inbox:
        """The inbox of the agents `receivers` (team indices): every edge's last received message."""
        receivers = np.asarray(receivers)
        parts = [np.arange(self.first[i], self.first[i + 1]) for i in receivers]
        edge = np.concatenate(parts) if parts else np.zeros(0, dtype=int)
        local = np.repeat(np.arange(len(receivers)), self.network.degree[receivers])
        keep = self.has[edge]
        edge, local = edge[keep], local[keep]
        held = self.held
        if held is None:
            return Inbox(receiver=local, sender=self.sender[edge], position=np.zeros((0, 3)), yaw=np.zeros(0),
                         stamp=np.zeros(0))
        return Inbox(receiver=local, sender=self.sender[edge], position=held["position"][edge],
                     yaw=held["yaw"][edge], stamp=held["stamp"][edge],
                     information=None if held["information"] is None else held["information"][edge],
                     prediction=None if held["prediction"] is None else held["prediction"][edge])


def _merge(base: Broadcasts, other: Broadcasts, rows: np.ndarray) -> Broadcasts:
    """`base` with the rows `rows` (N,) bool taken from `other`; the stamp becomes per agent."""
    def pick(a, b):
        if a is None or b is None:
            return a
        out = a.copy()
        out[rows] = b[rows]
        return out

    n = len(rows)
    stamp = np.where(rows, np.broadcast_to(other.stamp, n), np.broadcast_to(base.stamp, n)).astype(float)
    return dataclasses.replace(base, position=pick(base.position, other.position), yaw=pick(base.yaw, other.yaw),
                               stamp=stamp, information=pick(base.information, other.information),
                               prediction=pick(base.prediction, other.prediction))
