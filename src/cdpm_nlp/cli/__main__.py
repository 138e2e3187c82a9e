"""``python -m cdpm_nlp.cli``: the same as ``cdpm-nlp`` (``cdpm_nlp.__main__``)."""
import sys

from cdpm_nlp.__main__ import main

if __name__ == "__main__":
    sys.exit(main())
