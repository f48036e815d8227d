"""``python -m juggler``: the same command line as ``juggler``."""

from juggler.cli import main

if __name__ == "__main__":
    main(prog_name="juggler")
