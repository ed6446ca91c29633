"""The ``mecanum`` command.

User errors (:class:`~mecanum.errors.UserInputError`) print one line and exit with code 2;
anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import sys
from collections.abc import Iterator
from typing import Annotated, Any

import typer

from .errors import OutputError, UserInputError

#: Command modules in mecanum.commands; each exposes register(app).
COMMANDS = (
    "simulate",
    "identify",
    "identify_log",
    "track",
    "tune",
    "study",
    "reproduce",
    "size",
    "export",
    "validate",
    "sweep",
)

HELP = (
    "Dynamics, identification and control of four-wheel Mecanum vehicles (AGVs), after "
    "Tong et al. (2024), with the paper's printed equations available beside the exact "
    "model. SI units in files; angles in degrees only where a name ends in _deg."
)


def _version(value: bool) -> None:
    if value:
        from . import __version__

        typer.echo(f"mecanum {__version__}")
        raise typer.Exit()


def _root(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Show the version.")
    ] = False,
) -> None:
    """Dynamics, identification and control of Mecanum-wheel vehicles."""


def make_app(modules: tuple[str, ...] = COMMANDS) -> typer.Typer:
    """The typer app with the commands of ``modules`` (names in :data:`COMMANDS`)."""
    app = typer.Typer(
        name="mecanum",
        help=HELP,
        no_args_is_help=True,
        add_completion=False,
        pretty_exceptions_enable=False,
    )
    app.callback()(_root)
    for name in modules:
        try:
            mod = importlib.import_module(f".commands.{name}", __package__)
        except ModuleNotFoundError as e:  # a command still being written; the others work
            if e.name != f"{__package__}.commands.{name}":
                raise
            continue
        mod.register(app)
    return app


def invoked_modules(args: list[str]) -> tuple[str, ...]:
    """The command modules a run with ``args`` needs: the one named by the first argument
    (module ``identify_log`` is command ``identify-log``), or all of them for the help,
    ``--version`` or a name that is no command (whose error lists the commands).

    Importing every command module and building each command's options took ~80 ms of
    every run (loaded 2-core machine); a run uses one.
    """
    if args and not args[0].startswith("-"):
        name = args[0].replace("-", "_")
        if name in COMMANDS:
            return (name,)
    return COMMANDS


def __getattr__(name: str) -> Any:
    if name == "app":  # the whole app, built on first use (docs and tests read it)
        globals()["app"] = value = make_app()
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _click_exception_types() -> tuple[tuple[type, ...], tuple[type, ...]]:
    """UsageError and ClickException classes of whichever click typer runs on."""
    usage: list[type] = []
    base: list[type] = []
    for modname in ("typer._click.exceptions", "click.exceptions"):
        try:
            mod = importlib.import_module(modname)
        except ImportError:
            continue
        usage.append(mod.UsageError)
        base.append(mod.ClickException)
    return tuple(usage), tuple(base)


def _walk(cmd: Any) -> Iterator[Any]:
    yield cmd
    for sub in getattr(cmd, "commands", {}).values():
        yield from _walk(sub)


def build_command(args: list[str] | None = None) -> Any:
    """The click command of the app for ``args`` (:func:`invoked_modules`; all commands
    when None), with flags shown without a value placeholder (some typer versions print
    ``<bool>`` beside ``--quiet`` or ``--help``)."""
    import typer.main

    modules = COMMANDS if args is None else invoked_modules(args)
    cmd = typer.main.get_command(make_app(modules))
    for c in _walk(cmd):
        params = list(getattr(c, "params", []))
        with contextlib.suppress(Exception):  # the help option's API differs between versions
            ctx_cls = getattr(c, "context_class", None)
            helper = c.get_help_option(ctx_cls(c)) if ctx_cls is not None else None
            if helper is not None and getattr(c, "_help_option", None) is helper:
                params.append(helper)  # cached: the object the help screen shows
        for p in params:
            if getattr(p, "is_flag", False) and getattr(p, "metavar", None) is None:
                p.metavar = ""
    return cmd


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the app, turning user errors into one line and exit code 2.

    ``mecanum`` alone prints the help and exits 0. Write problems (disk full, read-only)
    print one line and exit 1; SIGINT exits 130 and SIGTERM 143, after the staged output
    has been removed.
    """
    from .io import install_signal_handlers, restore_signal_handlers

    if "matplotlib" not in sys.modules:
        # The command line writes figures to files only: the Agg backend, chosen before
        # matplotlib is first imported (no import here, so --help stays quick) and only
        # when the caller has not chosen one. The library itself never sets a backend.
        os.environ.setdefault("MPLBACKEND", "Agg")

    args = list(sys.argv[1:] if argv is None else argv)
    if not args:
        args = ["--help"]
    old = install_signal_handlers()
    try:
        return _run(args)
    finally:
        restore_signal_handlers(old)


def _run(args: list[str]) -> int:
    import signal

    from .io import Interrupted, received_signals

    try:
        # standalone_mode=False: click returns (not raises) the code of typer.Exit(n)
        rv = build_command(args).main(args=args, prog_name="mecanum", standalone_mode=False)
    except UserInputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except OutputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except typer.Exit as e:
        return int(e.exit_code or 0)
    except typer.Abort as e:  # click turns KeyboardInterrupt (and so SIGTERM) into Abort
        cause = e.__cause__ or e.__context__
        if isinstance(cause, Interrupted):
            print(f"interrupted ({cause.args[0]}); no partial output was left", file=sys.stderr)
            return 128 + cause.signum
        print("aborted", file=sys.stderr)
        return 130
    except Interrupted as e:
        print(f"interrupted ({e.args[0]}); no partial output was left", file=sys.stderr)
        return 128 + e.signum
    except KeyboardInterrupt:
        print("interrupted; no partial output was left", file=sys.stderr)
        return 130
    except Exception as e:  # click usage errors (typer ships its own click): one line, code 2
        usage, click_exc = _click_exception_types()
        if isinstance(e, usage):
            if type(e).__name__ == "NoArgsIsHelpError":  # `mecanum study`: help was printed
                return 0
            ctx = getattr(e, "ctx", None)
            where = ctx.command_path if ctx is not None else "mecanum"
            msg = " ".join(e.format_message().split())
            print(f"error: {where}: {msg}", file=sys.stderr)
            return 2
        if isinstance(e, click_exc):
            print(f"error: {' '.join(e.format_message().split())}", file=sys.stderr)
            return 2
        raise
    code = int(rv) if isinstance(rv, int) else 0
    if code == 130 and received_signals:  # typer returned 130 for our Interrupted
        signum = received_signals[-1]
        print(
            f"interrupted ({signal.Signals(signum).name}); no partial output was left",
            file=sys.stderr,
        )
        return 128 + signum
    return code


def exit_now(code: int) -> None:
    """End the process with ``code`` once the command has finished, skipping the
    interpreter's teardown when nothing can still be running.

    Tearing down a process that has loaded numba's compiler frees its typing and lowering
    registries object by object: 0.2-0.4 s of CPU after every command, longer than the
    25 s simulation of ``examples/longitudinal.toml`` itself (measured on 2 cores). By
    then the command has written its outputs (staged, fsynced and moved into place), so
    here the exit handlers run (``atexit``: logging, ``weakref.finalize``, temporary
    directories), both streams are flushed, and the process ends with ``os._exit``. When
    another thread or a child process is still alive, the ordinary exit waits for them
    as Python does. Used by the command-line entry points only; :func:`main` returns.
    """
    import atexit
    import threading

    alive = threading.active_count() > 1
    if "multiprocessing" in sys.modules:
        import multiprocessing

        alive = alive or bool(multiprocessing.active_children())
    if alive:
        sys.exit(code)
    atexit._run_exitfuncs()  # what Python's own exit would run first
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream: nothing left to deliver
            pass
    os._exit(code)


def run() -> None:
    """Console-script entry point (``mecanum``)."""
    exit_now(main())


if __name__ == "__main__":
    run()
