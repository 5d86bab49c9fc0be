"""Build the dashboard's UAV model, a small quadrotor made of trimesh primitives, and save it as ``uav.glb``.

Run from anywhere: ``python assets/make_uav_mesh.py`` writes ``assets/uav.glb`` next to this script.

The model is in metres, about 0.62 m across the rotor tips, centred on the origin, +x forward (the red nose),
+z up. The dashboard scales it up so that it stays visible over a kilometre-sized area.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import trimesh

ARM_LENGTH_M = 0.28
"""Centre of the body to the centre of a motor (m)."""
ROTOR_RADIUS_M = 0.11
BODY_COLOR = (245, 120, 0, 255)
ARM_COLOR = (40, 44, 52, 255)
MOTOR_COLOR = (25, 25, 28, 255)
ROTOR_COLOR = (90, 160, 255, 170)
NOSE_COLOR = (220, 30, 40, 255)
SKID_COLOR = (90, 90, 90, 255)


def _painted(mesh: trimesh.Trimesh, rgba: tuple[int, int, int, int]) -> trimesh.Trimesh:
    """``mesh`` with one PBR material of colour ``rgba`` (what glTF viewers render reliably)."""
    material = trimesh.visual.material.PBRMaterial(
        baseColorFactor=np.array(rgba, dtype=np.uint8),
        metallicFactor=0.2,
        roughnessFactor=0.6,
        alphaMode="BLEND" if rgba[3] < 255 else "OPAQUE",
    )
    mesh.visual = trimesh.visual.TextureVisuals(material=material)
    return mesh


def _moved(mesh: trimesh.Trimesh, xyz: tuple[float, float, float], yaw: float = 0.0) -> trimesh.Trimesh:
    transform = trimesh.transformations.rotation_matrix(yaw, (0, 0, 1))
    transform[:3, 3] = xyz
    mesh.apply_transform(transform)
    return mesh


def build_quadrotor() -> trimesh.Scene:
    """The quadrotor as a scene of coloured primitives (body, arms, motors, rotor discs, nose, skids)."""
    scene = trimesh.Scene()
    scene.add_geometry(_painted(trimesh.creation.box((0.22, 0.14, 0.07)), BODY_COLOR), node_name="body")
    scene.add_geometry(
        _moved(_painted(trimesh.creation.box((0.06, 0.10, 0.05)), NOSE_COLOR), (0.13, 0, 0)), node_name="nose"
    )
    for i, angle in enumerate(np.deg2rad([45.0, 135.0, 225.0, 315.0])):
        tip = (ARM_LENGTH_M * np.cos(angle), ARM_LENGTH_M * np.sin(angle))
        arm = trimesh.creation.box((ARM_LENGTH_M, 0.03, 0.02))
        scene.add_geometry(
            _moved(_painted(arm, ARM_COLOR), (tip[0] / 2, tip[1] / 2, 0.0), angle), node_name=f"arm{i}"
        )
        motor = trimesh.creation.cylinder(radius=0.025, height=0.05, sections=16)
        scene.add_geometry(
            _moved(_painted(motor, MOTOR_COLOR), (tip[0], tip[1], 0.02)), node_name=f"motor{i}"
        )
        rotor = trimesh.creation.cylinder(radius=ROTOR_RADIUS_M, height=0.006, sections=32)
        scene.add_geometry(
            _moved(_painted(rotor, ROTOR_COLOR), (tip[0], tip[1], 0.05)), node_name=f"rotor{i}"
        )
    for side in (-1.0, 1.0):
        skid = trimesh.creation.box((0.26, 0.015, 0.015))
        scene.add_geometry(
            _moved(_painted(skid, SKID_COLOR), (0.0, side * 0.075, -0.09)), node_name=f"skid{side:+.0f}"
        )
        for x in (-0.08, 0.08):
            leg = trimesh.creation.box((0.015, 0.015, 0.06))
            scene.add_geometry(
                _moved(_painted(leg, SKID_COLOR), (x, side * 0.075, -0.06)),
                node_name=f"leg{side:+.0f}{x:+.2f}",
            )
    return scene


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out",
        type=Path,
        default=Path(__file__).resolve().parent / "uav.glb",
        help="where to write the GLB (default: assets/uav.glb next to this script)",
    )
    args = parser.parse_args(argv)
    data = build_quadrotor().export(file_type="glb")
    args.out.write_bytes(data)
    print(f"wrote {args.out} ({len(data)} bytes)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
