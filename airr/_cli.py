"""What the Hydra apps (airr-synth, airr-bench, airr-fit) share: bad input as one line.

Each app composes its config once before Hydra runs (:func:`precheck`), so a typo or a wrong
type is reported as one line with exit status 2 (:func:`fail`), and turns every other
failure into one line too (``AIRR_DEBUG=1`` shows the traceback instead).
"""
from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any, Callable, NoReturn

#: Lines of OmegaConf's messages that only repeat the config's plumbing.
_NOISE = ("To append to your config use", "object_type=", "reference_type=")


class BadInput(Exception):
    """An error to report as one line with exit status 2."""


def one_line(err: BaseException) -> str:
    """Every informative line of an error and of its causes, joined (no traceback)."""
    parts: list[str] = []
    seen: set[int] = set()
    e: BaseException | None = err
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        for raw in str(e).splitlines():
            line = " ".join(raw.split())
            # a cause often repeats its parent's message: drop lines contained in an earlier
            # one, but keep short ones (a list of options: 'auto' is inside 'model/autoo')
            repeated = any(line == p or (len(line) > 24 and line in p) for p in parts)
            if line and not line.startswith(_NOISE) and "$VALUE" not in line and not repeated:
                parts.append(line)
        e = e.__cause__ if e.__cause__ is not None else (None if e.__suppress_context__ else e.__context__)
    return "; ".join(parts) or type(err).__name__


def fail(prog: str, message: str, status: int) -> NoReturn:
    """Prints ``prog: message`` as one line on stderr and exits with ``status``."""
    text = message if message.startswith(prog) else f"{prog}: {message}"
    print(" ".join(text.split()), file=sys.stderr, flush=True)
    sys.exit(status)


def precheck(
    argv: list[str],
    *,
    conf_dir: str | os.PathLike | Path | None,
    config_name: str,
    job_name: str,
    check: Callable[[Any], Any] | None = None,
) -> Any:
    """Composes the config the way the app will, so a typo or wrong type is one line; returns
    the config's object form (None for what is left to Hydra).

    Sweeps and Hydra's own commands (``-m``, ``--help``, ...) are left to Hydra, which
    composes per job. ``conf_dir=None``: the config is in Hydra's ConfigStore only.

    Raises:
        BadInput: ``"bad config: ..."`` for a config that does not compose or type-check
            (OmegaConf's type checks), or ``check``'s own ``ValueError`` message (``check``
            receives the config's object form).
    """
    from hydra import compose, initialize, initialize_config_dir
    from hydra._internal.utils import get_args_parser
    from omegaconf import OmegaConf

    args, _ = get_args_parser().parse_known_args(argv)
    if args.multirun or args.help or args.hydra_help or args.info or args.shell_completion:
        return None
    try:
        context = (initialize(config_path=None, version_base="1.3", job_name=job_name) if conf_dir is None
                   else initialize_config_dir(config_dir=str(conf_dir), version_base="1.3", job_name=job_name))
        with context:
            obj = OmegaConf.to_object(compose(config_name=config_name, overrides=list(args.overrides)))
    except Exception as exc:
        raise BadInput(f"bad config: {one_line(exc)}") from None
    if check is not None:
        try:
            check(obj)
        except ValueError as exc:  # the app's own checks say what is wrong themselves
            raise BadInput(str(exc)) from None
    return obj


def run_reporting_errors(prog: str, body: Callable[[], Any], bad_input: tuple[type[BaseException], ...]) -> None:
    """Runs ``body``; ``bad_input`` errors exit 2, any other failure exits 1, each as one line."""
    try:
        body()
    except bad_input as exc:
        fail(prog, str(exc), 2)
    except Exception as exc:
        if os.environ.get("AIRR_DEBUG"):
            raise
        fail(prog, f"{type(exc).__name__}: {one_line(exc)} (AIRR_DEBUG=1 shows the traceback)", 1)


def main_with_precheck(
    prog: str, argv: list[str] | None, app: Callable[[], Any], **precheck_kwargs: Any
) -> None:
    """The console entry: precheck ``argv`` (one line on a bad config), then run Hydra's app."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        precheck(argv, **precheck_kwargs)
    except BadInput as exc:
        fail(prog, str(exc), 2)
    sys.argv = [sys.argv[0], *argv]
    app()
