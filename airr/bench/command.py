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

Hydra writes nothing of its own (no ``outputs/`` folder, no log files) and leaves the working
directory alone, so relative paths in the settings are relative to where the command started.
"""
from __future__ import annotations

import sys
from typing import Any, Callable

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
        check: called with the settings before Hydra runs; a ``ValueError`` it raises is one
            line with exit status 2, before anything is measured or written.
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
    try:
        precheck(argv, conf_dir=None, config_name=name, job_name=name, check=check)
    except BadInput as exc:
        fail(prog, str(exc), 2)
    statuses: list[int] = []

    def job(cfg: DictConfig) -> None:
        def once() -> None:
            statuses.append(int(body(OmegaConf.to_object(cfg)) or 0))

        run_reporting_errors(prog, once, bad_input)

    app = hydra.main(version_base="1.3", config_path=None, config_name=name)(job)
    saved = sys.argv
    sys.argv = [prog, *argv, *_QUIET]
    try:
        app()
    finally:
        sys.argv = saved
    return max(statuses, default=0)
