"""`cdprkit ik`: cable lengths of one pose."""

from __future__ import annotations

import click
import numpy as np

from .options import domain_errors, geometry_argument, load_geometry


@click.command()
@geometry_argument
@click.option(
    "--pose",
    nargs=6,
    type=float,
    required=True,
    metavar="X Y Z A B C",
    help="Platform position in metres and XYZ angles in degrees (R = Rx(A) Ry(B) Rz(C)).",
)
@domain_errors
def ik(geometry: str, pose: tuple[float, ...]) -> None:
    """Print the cable lengths of GEOMETRY at one platform pose (inverse kinematics)."""
    robot = load_geometry(geometry)
    lengths = robot.inverse_kinematics_xyz(np.array(pose[:3]), np.radians(pose[3:]))
    width = max(len(n) for n in robot.cable_names)
    for name, length in zip(robot.cable_names, lengths):
        click.echo(f"{name:<{width}}  {length:.9f} m")
