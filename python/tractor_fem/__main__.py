"""``python -m tractor_fem``: the same as the ``tractor-fem`` command."""

from .cli import main

if __name__ == "__main__":
    raise SystemExit(main())
