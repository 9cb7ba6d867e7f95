"""``python -m robi._codegen``.

Rewrite every generated module (the closed-form ROBI kernel, the Whipple kernel and the copy of
SciPy's tableaux) from its generator.
"""

from __future__ import annotations

import sys

from robi._codegen import arm, tableaux, whipple


def main() -> None:
    """Rewrite ``arm/_kernel.py``, ``whipple/_kernel.py`` and ``integrate/_tableaux.py``."""
    outputs = ((arm.OUTPUT, arm.generate_source), (whipple.OUTPUT, whipple.generate_source),
               (tableaux.TABLEAUX_OUTPUT, tableaux.generate_tableaux_source))
    for path, generate in outputs:
        path.write_text(generate(), encoding="utf-8")
    print("wrote " + ", ".join(str(path) for path, _ in outputs), file=sys.stderr)


if __name__ == "__main__":
    main()
