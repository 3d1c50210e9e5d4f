"""The `harness` command installed with the package: the same CLI as the Rust binary, in process."""

import os
import signal
import sys


def main() -> None:
    from . import _native

    # The command runs in Rust with the GIL released, where Python's own Ctrl-C handler would
    # never run: Ctrl-C ends it as it ends the binary (every finished episode is on disk).
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    code = _native.main(["harness", *sys.argv[1:]])
    sys.stdout.flush()
    sys.stderr.flush()
    # As the binary does: every result is on disk by now, and Mesa's software drivers can crash in
    # their exit handlers, so the process ends without them.
    os._exit(code)


if __name__ == "__main__":
    main()
