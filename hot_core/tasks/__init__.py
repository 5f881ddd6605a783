"""A task is two files: its YAML (config/tasks/NAME.yaml, or a directory on $HOT_TASK_PATH)
and one small module with its rules (milestone gates and loss: a hot_core.tasks.base.Rules
subclass). It is found by its YAML alone and loaded once into one `Task` that every layer
receives:

    task = load_task("NAME")               # a name on the task path, or the YAML's path
    task.name, task.path, task.digest       # the digest of its parsed YAML and its rules' source
    task.cfg                                # the validated YAML, shared: read it, never write it
    task.config(overrides)                  # a private copy, sections updated with overrides
    task.milestones, task.functions         # milestone names in order, function-group labels
    task.grammar(**overrides)               # its hot_core.grammar.Grammar (one per process)
    task.rules                              # the rules class
    task.reference_design(check=True)       # the paper's tool for it, a hot_core.design.Design
    task_names()                            # every task file on the task path

The module is the YAML's `module:` (MODULE:CLASS, or FILE.py[:CLASS] beside the YAML), else
NAME.py beside the YAML, else the package's hot_core.tasks.NAME; the class is the one Rules
subclass it defines (or the one named). A task without a module is grammar-only (test
fixtures): it has a design space but cannot be simulated. Nothing else names a task.
"""
from __future__ import annotations

import copy
import hashlib
import importlib
import importlib.util
import inspect
import json
from pathlib import Path

import yaml

from hot_core import task_dirs, task_names, task_yaml_path  # noqa: F401 (task_dirs, task_names: re-exported)
from hot_core.errors import ConfigError

_LOADED: dict = {}   # resolved path -> (mtime_ns, Task)
PHYSICS_SECTIONS = ("sim", "scene", "mount", "drive", "action", "thresholds", "loss", "optimizer")


class Task:
    """One loaded task (module docstring). Compared and hashed by identity: one per file."""

    def __init__(self, path: Path, raw: dict):
        from hot_core.tasks import schema
        schema.validate(raw, path)
        if raw["name"] != path.stem:
            raise ConfigError(path, "name", f"must be the file's name {path.stem!r}, got {raw['name']!r}")
        self.name: str = raw["name"]
        self.path: Path = path
        self.cfg: dict = raw
        self._rules = None
        self._rules_source = ""
        self._grammars: dict = {}
        self._check_milestones()

    def __repr__(self):
        return f"Task({self.name!r}, {str(self.path)!r})"

    # -- what the YAML says ---------------------------------------------------------------
    @property
    def milestones(self) -> list[str]:
        return [m["name"] for m in self.cfg["milestones"]]

    @property
    def functions(self) -> tuple:
        return tuple(self.cfg["grammar"]["functions"])

    @property
    def simulated(self) -> bool:
        """Whether the task has a scene (a grammar-only fixture has none)."""
        return "scene" in self.cfg

    def config(self, overrides: dict | None = None) -> dict:
        """A private copy of the task's configuration, each section of `overrides` merged in."""
        cfg = copy.deepcopy(self.cfg)
        for sec, vals in (overrides or {}).items():
            cfg.setdefault(sec, {}).update(vals)
        return cfg

    def _check_milestones(self):
        names = self.milestones
        if len(set(names)) != len(names):
            raise ConfigError(self.path, "milestones", f"names must be distinct, got {names}")
        for i, m in enumerate(self.cfg["milestones"]):
            if m.get("credit") is not None and m["credit"] not in self.functions:
                raise ConfigError(self.path, f"milestones[{i}].credit",
                                  f"{m['credit']!r} is not one of grammar.functions {list(self.functions)}")

    @property
    def digest(self) -> str:
        """What the task's evaluations depend on in its own files: the parsed YAML and the
        source of its rules module."""
        text = json.dumps(self.cfg, sort_keys=True, default=str) + self._module_source()
        return hashlib.sha256(text.encode()).hexdigest()

    # -- its grammar ----------------------------------------------------------------------
    def grammar(self, **overrides):
        """The task's Grammar with `overrides` of its grammar section (tests, ablations, smaller
        spaces), one per process and overrides: its tables and interned ids are shared."""
        key = tuple(sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in overrides.items()))
        g = self._grammars.get(key)
        if g is None:
            from hot_core.grammar import Grammar, task_grammar
            g = self._grammars[key] = Grammar(task_grammar(self, **{k: list(v) if isinstance(v, tuple) else v
                                                                     for k, v in key}))
        return g

    # -- its rules ----------------------------------------------------------------------
    def _module_spec(self) -> tuple[str, str | None, Path | None]:
        """(module name, class name or None, file or None) of the rules module."""
        spec = self.cfg.get("module")
        if spec:
            mod, _, cls = spec.partition(":")
            if mod.endswith(".py"):
                return f"hot_task_{self.name}", cls or None, (self.path.parent / mod)
            return mod, cls or None, None
        beside = self.path.parent / f"{self.name}.py"
        if beside.is_file():
            return f"hot_task_{self.name}", None, beside
        return f"hot_core.tasks.{self.name}", None, None

    def _module_source(self) -> str:
        if not self._rules_source:
            name, _, file = self._module_spec()
            if file is None:
                found = importlib.util.find_spec(name) if _importable(name) else None
                file = Path(found.origin) if found is not None and found.origin else None
            self._rules_source = file.read_text() if file is not None and file.is_file() else "(no rules module)"
        return self._rules_source

    @property
    def rules(self):
        """The task's Rules subclass (loaded on first use)."""
        if self._rules is None:
            self._rules = self._load_rules()
        return self._rules

    def _load_rules(self):
        from hot_core.tasks.base import Rules
        name, cls_name, file = self._module_spec()
        where = "module" if self.cfg.get("module") else "(file)"
        if file is not None:
            if not file.is_file():
                raise ConfigError(self.path, where, f"no rules module {file}")
            spec = importlib.util.spec_from_file_location(name, file)
            mod = importlib.util.module_from_spec(spec)
            import sys
            sys.modules[name] = mod
            spec.loader.exec_module(mod)
        else:
            if not _importable(name):
                raise ConfigError(self.path, where,
                                  f"task {self.name!r} has no rules module: write {self.name}.py beside "
                                  f"{self.path.name} (a hot_core.tasks.base.Rules subclass) or name one with "
                                  "`module: MODULE:CLASS`")
            mod = importlib.import_module(name)
        if cls_name:
            cls = getattr(mod, cls_name, None)
            if not (inspect.isclass(cls) and issubclass(cls, Rules)):
                raise ConfigError(self.path, where, f"{name} has no Rules subclass {cls_name!r}")
        else:
            found = [c for _, c in inspect.getmembers(mod, inspect.isclass)
                     if issubclass(c, Rules) and c is not Rules and c.__module__ == mod.__name__]
            if len(found) != 1:
                raise ConfigError(self.path, where, f"{name} must define exactly one Rules subclass "
                                                    f"(found {[c.__name__ for c in found]}); or name it MODULE:CLASS")
            cls = found[0]
        for section in PHYSICS_SECTIONS:
            if section not in self.cfg:
                raise ConfigError(self.path, section, "missing section (a task with rules is simulated)")
        for section, keys in (("thresholds", cls.THRESHOLDS + Rules.THRESHOLDS), ("loss", cls.LOSS + Rules.LOSS)):
            for k in keys:
                if k not in self.cfg.get(section, {}):
                    raise ConfigError(self.path, f"{section}.{k}", f"missing (the rules {cls.__name__} need it)")
        return cls

    # -- its reference tool -------------------------------------------------------------
    def reference_design(self, check: bool = True):
        """The task's reference tool (its YAML's reference_tool, in the Design structure format).
        check: refuse one that hot_core.validate does not pass, naming the file and the key."""
        from hot_core.design import Design, check_structure
        structure = self.cfg.get("reference_tool")
        if structure is None:
            raise ValueError(f"no reference tool for task {self.name!r}: {self.path} has no reference_tool section")
        check_structure(structure, str(self.path), key="reference_tool")
        d = Design(task=self.name, structure=copy.deepcopy(structure),
                   provenance={"source": "reference tool of the paper's implementation"})
        if check:
            from hot_core.validate import check_tool
            _, why = check_tool(self, d)
            if why:
                raise ConfigError(self.path, "reference_tool", why)
        return d


def _importable(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):
        return False


def load_task(task) -> Task:
    """The Task for a name on the task path or a YAML path, loaded once per process (again
    only when its file changes); a Task is returned as it is."""
    if isinstance(task, Task):
        return task
    p = Path(str(task))
    path = p if p.suffix in (".yaml", ".yml") and p.is_file() else task_yaml_path(str(task))
    key = path.resolve()
    mtime = key.stat().st_mtime_ns
    hit = _LOADED.get(key)
    if hit is not None and hit[0] == mtime:
        return hit[1]
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(path, "(file)", f"invalid YAML: {exc}") from None
    t = Task(path, raw)
    _LOADED[key] = (mtime, t)
    return t


def reference_design(task, check: bool = True):
    """The reference tool of a task (a Task or its name): Task.reference_design."""
    return load_task(task).reference_design(check)
