"""stable-baselines3 agents for dea-gym: training (``dea-gym train``), residual feedforward correction,
and the committed models behind the :class:`baselines.base.Agent` interface.

Submodules: ``options`` (the train options), ``hyperparams`` (rl-zoo3-style YAML), ``residual``
(feedforward + correction), ``seeds``, ``validation``, ``train``, ``agent`` (``SB3Agent``).
Importing ``agent`` or ``options`` does not import torch; stable-baselines3 loads with the first model.
"""
