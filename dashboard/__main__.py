"""``python -m dashboard``: the dashboard's launcher (``dashboard.cli``)."""

from dashboard.cli import main

if __name__ == "__main__":
    raise SystemExit(main(prog="python -m dashboard"))
