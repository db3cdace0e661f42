"""The single benchmarks' command line: each is a Hydra app over its settings dataclass.

Every benchmark airr ships takes its settings the same way, as ``key=value`` overrides of a
typed schema, because the studies that need more than one process (the coverage study's jobs,
a sweep over a setting) need Hydra's multirun and its launchers, and airr-synth, airr-fit,
airr-ingest and airr-bench are Hydra apps already. So ``python -m airr.bench.render_speed
resolution=64 spp=16`` reads like ``airr-fit render.spp=16``, a typo in a key or a wrong type
is one line naming it (exit status 2), ``-m`` sweeps any setting, and ``--help`` prints the
module's docstring and its settings with their defaults.

A benchmark module declares a dataclass (its settings, each with a default; a setting without
one is ``MISSING`` and must be given) and a function that takes an instance and returns an exit
status, and ends with::

    def main(argv: list[str] | None = None) -> int:
        return run_command(PROG, Settings, _run, argv)

    if __name__ == "__main__":
        raise SystemExit(main())

A single run writes nothing of Hydra's own (no ``outputs/`` folder, no log files) and leaves
the working directory alone, so relative paths in the settings are relative to where the
command started. A sweep (``-m``) keeps Hydra's record of it, ``multirun/DATE/TIME/multirun.yaml``
(``hydra.sweep.dir=DIR`` puts it elsewhere); its jobs run one after another in this process.

A ``ValueError`` (the ``bad_input`` default) is bad input, exit status 2: a benchmark checks its
settings in ``check``, before anything is measured, so what reaches the body as a
``ValueError`` is input the measurement cannot use (a dataset without an edge, a folder without
the file it needs).
"""
from __future__ import annotations

import contextlib
import dataclasses
import sys
from typing import Any, Callable, Iterator

from airr._cli import BadInput, fail, precheck, run_reporting_errors

__all__ = ["command_name", "run_command"]

#: Hydra's own settings for every benchmark command: no log files, no output folder, no chdir.
_QUIET = ["hydra/job_logging=none", "hydra/hydra_logging=none", "hydra.run.dir=.", "hydra.output_subdir=null",
          "hydra.job.chdir=false"]


def command_name(prog: str) -> str:
    """The ConfigStore name of the command ``prog`` (``"python -m airr.bench.render_speed"`` ->
    ``"bench_command_render_speed"``)."""
    return "bench_command_" + prog.rsplit(".", 1)[-1]


def _help(prog: str, schema: type, doc: str | None) -> None:
    from omegaconf import OmegaConf

    print(f"usage: {prog} [KEY=VALUE ...]   (Hydra overrides; -m sweeps, e.g. KEY=1,2)\n")
    if doc:
        print(doc.strip() + "\n")
    print("settings (defaults; ??? : must be given):")
    print("\n".join("  " + line for line in OmegaConf.to_yaml(OmegaConf.structured(schema)).splitlines()))


def run_command(
    prog: str,
    schema: type,
    body: Callable[[Any], int | None],
    argv: list[str] | None = None,
    *,
    check: Callable[[Any], Any] | None = None,
    bad_input: tuple[type[BaseException], ...] = (ValueError,),
    doc: str | None = None,
) -> int:
    """Runs ``body`` on the settings ``schema`` composed from ``argv`` (``key=value`` overrides);
    returns its exit status (``None`` counts as 0; under ``-m``, the largest over the jobs).

    Args:
        prog: the command as a user types it (``"python -m airr.bench.render_speed"``); the
            prefix of every error line.
        schema: the settings dataclass; every field has a default or is ``MISSING``.
        body: takes the settings (an instance of ``schema``) and returns an exit status.
        argv: the arguments; ``None``: ``sys.argv[1:]``.
        check: called with the settings before Hydra runs (under ``-m``, at the start of each
            job); a ``ValueError`` it raises is one line with exit status 2, before anything is
            measured or written.
        bad_input: the errors of ``body`` reported as bad input (status 2); any other failure
            is one line with status 1 (``AIRR_DEBUG=1`` shows the traceback).
        doc: what ``--help`` prints above the settings (the module's docstring).
    """
    import hydra
    from hydra.core.config_store import ConfigStore
    from omegaconf import DictConfig, OmegaConf

    argv = sys.argv[1:] if argv is None else list(argv)
    if any(a in ("-h", "--help") for a in argv):
        _help(prog, schema, doc)
        return 0
    name = command_name(prog)
    ConfigStore.instance().store(name=name, node=schema)
    groups = _HiddenGroups(ConfigStore.instance(), [f.name for f in dataclasses.fields(schema)])
    try:
        with groups.hidden():
            settings = precheck(argv, conf_dir=None, config_name=name, job_name=name)
        if settings is not None and check is not None:
            check(settings)
    except (BadInput, ValueError) as exc:  # a bad config, or the command's own check saying what is wrong
        fail(prog, str(exc), 2)
    checked = settings is not None  # a sweep's jobs (-m) are left to Hydra: each is checked in its job
    statuses: list[int] = []

    def job(cfg: DictConfig) -> None:
        settings = OmegaConf.to_object(cfg)

        def once() -> None:
            if check is not None and not checked:
                check(settings)
            statuses.append(int(body(settings) or 0))

        with groups.shown():  # the body may compose another app's config (airr-fit's)
            run_reporting_errors(prog, once, bad_input)

    app = hydra.main(version_base="1.3", config_path=None, config_name=name)(job)
    saved = sys.argv
    sys.argv = [prog, *argv, *_QUIET]
    try:
        with groups.hidden():
            app()
    finally:
        sys.argv = saved
    return max(statuses, default=0)


class _HiddenGroups:
    """The ConfigStore's config groups named like a setting, taken out while a command's
    settings are composed.

    The ConfigStore is global: once ``airr.fit`` is imported, its groups (``mtf``, ``model``,
    ``data``, ...) are on every app's search path, and Hydra reads ``mtf=exact`` as a choice in
    the group ``mtf`` rather than as the setting ``mtf``.
    """

    def __init__(self, store: Any, names: list[str]) -> None:
        self._repo = store.repo
        self._names = names
        self._taken: dict[str, Any] = {}

    @contextlib.contextmanager
    def hidden(self) -> Iterator[None]:
        self._taken = {n: self._repo.pop(n) for n in self._names if isinstance(self._repo.get(n), dict)}
        try:
            yield
        finally:
            self._repo.update(self._taken)
            self._taken = {}

    @contextlib.contextmanager
    def shown(self) -> Iterator[None]:
        taken = dict(self._taken)
        self._repo.update(taken)
        try:
            yield
        finally:
            for n in taken:
                self._repo.pop(n, None)
