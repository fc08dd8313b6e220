"""The messages of agents that are not DMC agents (flown by a caller, by a failsafe, ...).

Such an agent sends what a DMC agent sends, position [m] and yaw [rad], and for the fields that
only a DMC agent has: its (x, y, psi) as information state (the "information_state" reading of
(4.3)) and its position held over the horizon as predicted trajectory (rules that want the
senders' predictions).  Used by the mixed teams of the environments (`mjdmc.envs.mixed`) and by
the "hover" fault (`mjdmc.control.fallback`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjdmc.control.messages import Broadcasts


def held_messages(sent: Broadcasts, agents: np.ndarray, position: np.ndarray, yaw: np.ndarray) -> Broadcasts:
    """`sent` with the messages of the agents `agents` (team indices) replaced by what an agent
    that is not a DMC agent sends: `position` (A, 3) [m] and `yaw` (A,) [rad], its (x, y, psi) as
    information state and its position held over the horizon as prediction."""
    if len(agents) == 0:
        return sent
    pos, psi = sent.position.copy(), sent.yaw.copy()
    pos[agents], psi[agents] = position, yaw
    information, prediction = sent.information, sent.prediction
    if information is not None:
        information = information.copy()
        information[agents] = np.column_stack([position[:, :2], yaw])
    if prediction is not None:
        prediction = prediction.copy()
        prediction[agents] = position[:, :, None]
    return dataclasses.replace(sent, position=pos, yaw=psi, information=information, prediction=prediction)
