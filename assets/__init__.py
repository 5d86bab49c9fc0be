"""Static files the project ships: the UAV mesh the dashboard draws (``uav.glb``, made by
``make_uav_mesh.py``) and the pretrained attention NOP (``attention_nop.pt``, its validation set
``attention_nop.valid.npz``). Installed with the packages, so a non-editable install finds them."""

from pathlib import Path

ASSETS = Path(__file__).resolve().parent
"""The folder of the shipped files."""
