"""Watch the CHP/NOP Stackelberg game train in a live 3D browser dashboard: ``python run_dashboard.py``.

The thin launcher of ``dashboard.cli`` (also ``python -m dashboard`` and the installed
``uav-wsn-dashboard``); ``python run_dashboard.py --help`` lists the options.
"""

from dashboard.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
