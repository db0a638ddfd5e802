"""Baseline agents for dea-gym, behind one interface (:class:`dea_gym.agents.Agent`) and one registry of names."""

from __future__ import annotations

from collections.abc import Callable

from baselines.base import Agent
from baselines.feedforward import Feedforward
from baselines.feedforward_pid import FeedforwardPID
from baselines.ilc import ILC
from baselines.mpc import MPC
from baselines.nmpc import NMPC
from baselines.pid import PIDAgent
from baselines.rl.agent import rl_agent_factories
from baselines.shaped_feedforward import ShapedFeedforward
from baselines.visco_feedforward import ViscoFeedforward
from dea_gym.agents import make_agent

AGENTS: dict[str, Callable[[], Agent]] = {
    Feedforward.name: Feedforward,
    ShapedFeedforward.name: ShapedFeedforward,
    PIDAgent.name: PIDAgent,
    FeedforwardPID.name: FeedforwardPID,
    ILC.name: ILC,
    MPC.name: MPC,
    NMPC.name: NMPC,
    ViscoFeedforward.name: ViscoFeedforward,
}
"""Name -> factory of every built-in agent (:func:`dea_gym.agents.make_agent`, also ``baselines.make_agent``,
makes them, and agents that other packages register or that are given by import path)."""
AGENTS.update(rl_agent_factories())  # <agent>@seed<k>: the committed SB3 models (baselines/rl/models/manifest.json)


__all__ = ["AGENTS", "Agent", "Feedforward", "make_agent"]
