"""The sim world records the robot's contacts with the cell (ground truth for scoring)."""

from __future__ import annotations

from cell.hardware import CellDrivers
from drivers.sim import SimWorld
from drivers.sim.bullet import p


def test_a_robot_pushed_into_the_table_is_recorded_and_its_resting_base_is_not(
    sim_cell: CellDrivers,
) -> None:
    world = sim_cell.world
    assert isinstance(world, SimWorld)
    world.rebuild()
    world.watch_robot_contacts()
    world.step(40)
    assert world.take_robot_contacts() == {}  # standing still: nothing new
    pos, orn = p.getBasePositionAndOrientation(world.robot_body, physicsClientId=world.client)
    p.resetBasePositionAndOrientation(
        world.robot_body, [pos[0], pos[1], pos[2] - 0.6], orn, physicsClientId=world.client
    )
    world.step(8)
    contacts = world.take_robot_contacts()
    assert contacts.get("table", 0) > 0, contacts
    assert world.take_robot_contacts() == {}  # taken: the next call starts afresh
