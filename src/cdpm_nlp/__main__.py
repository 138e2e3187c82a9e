"""``cdpm-nlp`` (the console script) and ``python -m cdpm_nlp``: the CLI process takes Ctrl-C and
stdout over (``shutdown``) before the heavy imports of ``cli.main``, so an interrupt during them is clean too."""
from __future__ import annotations

import sys

from cdpm_nlp.shutdown import take_over


def main() -> int:
    take_over()
    from cdpm_nlp.cli.main import main as cli_main

    return cli_main()


if __name__ == "__main__":
    sys.exit(main())
