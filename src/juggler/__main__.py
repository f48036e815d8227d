"""``python -m juggler``, and the ``juggler`` script: the command line of ``juggler.cli``."""

import signal
import sys


def run() -> None:
    """The ``juggler`` command, with Ctrl-C in one line from its first instant to its last.

    ``juggler.cli`` itself says what an interrupted command kept (``cli.on_interrupt``), but
    only once it is running: importing the command line takes a few tenths of a second
    (click, rich, NumPy, MuJoCo), and a Ctrl-C then printed an import traceback. After the
    command has returned, the interpreter's clean-up (joblib's workers shutting down) ran
    exit handlers, where a Ctrl-C printed another; there is nothing left to keep by then, so
    Ctrl-C ends the process at once, by the signal.
    """
    tolerate_narrow_encodings()
    try:
        from juggler.cli import main
    except KeyboardInterrupt:
        sys.stderr.write("juggler: interrupted while starting; nothing was run\n")
        sys.exit(128 + signal.SIGINT)
    try:
        main(prog_name="juggler")
    finally:
        signal.signal(signal.SIGINT, signal.SIG_DFL)


def tolerate_narrow_encodings() -> None:
    """Write what an output's encoding cannot hold (Δ, ρ, ∂, −, ² under
    ``PYTHONIOENCODING=ascii``, a latin-1 locale, an old Windows console) as ``\\N{...}``
    escapes, instead of ending the command with a UnicodeEncodeError's traceback; UTF-8
    outputs, the usual, are left as they are."""
    for stream in (sys.stdout, sys.stderr):
        encoding = getattr(stream, "encoding", None) or "ascii"
        try:
            "Δρ∂−²σ✓✗–→×".encode(encoding)
        except (UnicodeEncodeError, LookupError):
            reconfigure = getattr(stream, "reconfigure", None)
            if reconfigure is not None:
                reconfigure(errors="namereplace")


if __name__ == "__main__":
    run()
