"""Finding agents: by a built-in name, by a name another package registers, or by import path.

An agent is asked for by a string, its *spec*, in one of three forms, tried in this order:

1. a built-in name (``"feedforward"``, ``"mpc"``, ``"ppo@seed0"``, ...): the agents of the
   collections in the entry-point group :data:`COLLECTION_GROUP`, where dea-gym registers its
   baselines (``baselines = "baselines:AGENTS"``, a mapping of names to factories); nothing in
   ``dea_gym`` imports ``baselines``;
2. a name registered by an installed package in the entry-point group :data:`ENTRY_POINT_GROUP`
   (``[project.entry-points."dea_gym.agents"]`` in its ``pyproject.toml``: ``myagent =
   "mypkg.agents:make_agent"``); a built-in name cannot be taken over;
3. an import path ``module:factory`` (``"mymod:factory"``, ``"mypkg.agents:MyAgent"``), imported
   as ``python -m`` would: with the current directory first on ``sys.path``.

The name or import path gives a factory: a callable taking no arguments (an :class:`Agent` subclass, a
function) that returns an :class:`Agent`. Anything else fails with an :class:`AgentSpecError`
(a ``ValueError``) that names the spec and says what is expected.
"""

from __future__ import annotations

import hashlib
import os
import re
import sys
import warnings
from collections.abc import Callable, Mapping
from importlib import import_module
from importlib.metadata import EntryPoint, entry_points
from pathlib import Path
from types import ModuleType
from typing import Any

from dea_gym.agents.base import Agent, Knowledge

ENTRY_POINT_GROUP = "dea_gym.agents"
"""The entry-point group through which installed packages register agents by name."""
COLLECTION_GROUP = "dea_gym.agent_collections"
"""The entry-point group of the built-in agents: each entry point names a mapping of agent names to
factories (dea-gym's own: ``baselines = "baselines:AGENTS"``)."""

IMPORT_PATH = re.compile(r"(?P<module>[A-Za-z_]\w*(?:\.[A-Za-z_]\w*)*):(?P<attribute>[A-Za-z_]\w*(?:\.[A-Za-z_]\w*)*)")
"""An import path ``module:factory``: dotted Python names on both sides of one colon (the factory
may be an attribute of an attribute, ``mymod:MyAgent.default``)."""

EXAMPLE = "'mymod:make_agent' for a function make_agent in mymod.py in the current directory"


class AgentSpecError(ValueError):
    """An agent spec that does not give an :class:`Agent`; the message names it and the fix."""


def builtin_agents() -> dict[str, Callable[[], Agent]]:
    """The built-in agents, name -> factory: every collection of :data:`COLLECTION_GROUP`, loaded
    (and so imported) on first use. ``AgentSpecError`` if there is none: dea-gym is not installed."""
    if not _collections:
        found = sorted(entry_points(group=COLLECTION_GROUP), key=lambda ep: ep.name)
        if not found:
            raise AgentSpecError(
                f"no built-in agents: the entry-point group {COLLECTION_GROUP!r} is empty, so dea-gym is not "
                'installed in this environment; install it (pip install -c constraints.txt -e ".[rl,fast,nmpc]")'
            )
        _collections.extend(ep.load() for ep in found)
    return {name: factory for collection in _collections for name, factory in collection.items()}


def builtin_packages() -> list[str]:
    """The top-level packages that hold the built-in agents (dea-gym's: ``baselines``), from the
    entry points of :data:`COLLECTION_GROUP`, without importing them."""
    names = (ep.value.partition(":")[0].partition(".")[0] for ep in entry_points(group=COLLECTION_GROUP))
    return sorted(set(names))


_collections: list[Mapping[str, Callable[[], Agent]]] = []
"""The loaded collections of :data:`COLLECTION_GROUP` (each as its package keeps it, so the built-in
agents are what the package holds at each call)."""


def registered_agents() -> dict[str, EntryPoint]:
    """The agents installed packages register in :data:`ENTRY_POINT_GROUP`: name -> entry point.

    A name registered twice is an :class:`AgentSpecError`; one that a built-in agent already has
    is left out with a warning.
    """
    found: dict[str, EntryPoint] = {}
    builtins = builtin_agents()
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in builtins:
            warnings.warn(
                f"entry point {ep.name!r} = {ep.value!r} of group {ENTRY_POINT_GROUP!r} is left out: "
                f"{ep.name!r} is a built-in agent; register it under another name",
                UserWarning,
                stacklevel=2,
            )
        elif ep.name in found and found[ep.name].value != ep.value:
            raise AgentSpecError(
                f"agent {ep.name!r} is registered twice in entry-point group {ENTRY_POINT_GROUP!r}, "
                f"as {found[ep.name].value!r} and {ep.value!r}; uninstall one of the packages or use an import path"
            )
        else:
            found[ep.name] = ep
    return found


def agent_names() -> list[str]:
    """Every agent that has a name: the built-in ones, then those installed packages register."""
    return [*builtin_agents(), *registered_agents()]


def agent_factory(spec: str) -> Callable[[], Any]:
    """The factory ``spec`` names (module doc), imported but not called."""
    if not isinstance(spec, str) or not spec:
        raise AgentSpecError(f"agent must be a non-empty string (a name or 'module:factory'); got {spec!r}")
    builtins = builtin_agents()
    if spec in builtins:
        return builtins[spec]
    registered = registered_agents()
    if spec in registered:
        return _resolve(spec, registered[spec].value, f"entry point {spec!r} of group {ENTRY_POINT_GROUP!r}")
    if ":" in spec:
        return _resolve(spec, spec, "import path")
    raise AgentSpecError(
        f"agent {spec!r} is neither an agent name ({agent_names()}) nor an import path 'module:factory'; "
        f"for your own agent give its factory's import path, e.g. {EXAMPLE}"
    )


def make_agent(spec: str) -> Agent:
    """A new agent from ``spec`` (module doc): its factory called, and checked to return an
    :class:`Agent` whose ``trials`` and ``knowledge`` are valid."""
    factory = agent_factory(spec)
    try:
        agent = factory()
    except Exception as e:
        raise AgentSpecError(
            f"agent {spec!r}: its factory {_qualname(factory)} raised {type(e).__name__}: {e} "
            "(a factory is called with no arguments and must return an Agent)"
        ) from e
    if not isinstance(agent, Agent):
        raise AgentSpecError(
            f"agent {spec!r}: its factory {_qualname(factory)} returned {type(agent).__name__} {agent!r:.60}, "
            "not an Agent; "
            "it must return an instance of a subclass of dea_gym.agents.Agent (also importable as baselines.Agent)"
        )
    trials = agent.trials
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 0:
        raise AgentSpecError(
            f"agent {spec!r}: trials must be an integer >= 0 (earlier attempts of the task it needs); got {trials!r}"
        )
    if not isinstance(agent.knowledge, Knowledge):
        raise AgentSpecError(
            f"agent {spec!r}: knowledge must be a dea_gym.agents.Knowledge; got {agent.knowledge!r:.60}"
        )
    return agent


def agent_module(spec: str) -> ModuleType | None:
    """The module of the factory of an agent from outside ``baselines`` (an entry point or an
    import path); ``None`` for a built-in agent."""
    if spec in builtin_agents():
        return None
    registered = registered_agents()
    path = registered[spec].value if spec in registered else spec
    agent_factory(spec)  # imports it, or says why it cannot
    return sys.modules[path.partition(":")[0]]


def module_root(module: ModuleType) -> str | None:
    """The ``sys.path`` entry ``module`` was imported from (``None`` for a module without a file)."""
    if getattr(module, "__file__", None) is None:
        return None
    path = Path(module.__file__).resolve()
    if path.name == "__init__.py":
        path = path.parent
    for _ in module.__name__.split("."):
        path = path.parent
    return str(path)


def module_fingerprint(module: ModuleType) -> str:
    """sha256 over the files of ``module``'s top-level package (every file under its folder,
    ``__pycache__`` left out), with their paths; for a module outside a package, over its file: a
    changed agent, or a changed config or model file in its package, changes it."""
    root = module_root(module)
    if root is None:
        raise AgentSpecError(
            f"module {module.__name__!r} has no file, so a benchmark cannot tell when it changes; give it a file"
        )
    in_package = "." in module.__name__ or Path(module.__file__).name == "__init__.py"
    folder = Path(root) / module.__name__.partition(".")[0]
    files = (
        sorted(p for p in folder.rglob("*") if p.is_file() and "__pycache__" not in p.parts)
        if in_package
        else [Path(module.__file__).resolve()]
    )
    digest = hashlib.sha256()
    for path in files:
        digest.update(f"{path.relative_to(root).as_posix()}\0".encode())
        digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


def _resolve(spec: str, path: str, kind: str) -> Callable[[], Any]:
    """The callable at import path ``path`` (given as ``kind``) of agent ``spec``."""
    match = IMPORT_PATH.fullmatch(path)
    if match is None:
        raise AgentSpecError(
            f"agent {spec!r}: {kind} {path!r} is not of the form 'module:factory' (dotted Python names on either side "
            f"of one colon, no spaces), e.g. {EXAMPLE}"
        )
    module = _import(spec, match["module"])
    obj: Any = module
    for i, part in enumerate(match["attribute"].split(".")):
        if not hasattr(obj, part):
            where = match["module"] + "".join(f".{p}" for p in match["attribute"].split(".")[:i])
            callables = (
                sorted(n for n, v in vars(obj).items() if callable(v) and not n.startswith("_"))
                if hasattr(obj, "__dict__")
                else []
            )
            raise AgentSpecError(
                f"agent {spec!r}: {where} ({getattr(module, '__file__', 'no file')}) has no attribute {part!r}; "
                f"its callables are {callables}"
            )
        obj = getattr(obj, part)
    if not callable(obj):
        raise AgentSpecError(
            f"agent {spec!r}: {match['module']}.{match['attribute']} is not callable "
            f"(it is {type(obj).__name__} {obj!r:.40}); "
            "it must be a factory (an Agent subclass or a function of no arguments) that returns an Agent"
        )
    return obj


def _import(spec: str, name: str) -> ModuleType:
    """Module ``name`` of agent ``spec``, imported with the current directory on ``sys.path``."""
    cwd = os.getcwd()
    if cwd not in sys.path and "" not in sys.path:
        sys.path.insert(0, cwd)
    try:
        return import_module(name)
    except ModuleNotFoundError as e:
        if e.name is not None and (name == e.name or name.startswith(f"{e.name}.")):
            raise AgentSpecError(
                f"agent {spec!r}: no module named {e.name!r} in the current directory ({cwd}) or on sys.path; "
                f"check the spelling, run from the folder that holds {e.name.replace('.', '/')}.py, "
                "or install its package"
            ) from None
        raise AgentSpecError(f"agent {spec!r}: importing module {name!r} failed: {type(e).__name__}: {e}") from e
    except Exception as e:
        raise AgentSpecError(f"agent {spec!r}: importing module {name!r} raised {type(e).__name__}: {e}") from e


def _qualname(obj: Any) -> str:
    return f"{getattr(obj, '__module__', '?')}.{getattr(obj, '__qualname__', type(obj).__name__)}"
