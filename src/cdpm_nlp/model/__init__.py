"""Descriptions (frozen dataclasses, SI units) and scenario files: a robot of any kind
(``robot.Robot``: the planar point mass of the paper; ``platform.BodyRobot``: planar or spatial, point
mass or rigid platform), its inverse settings and workspace grid, paths (``paths``), the CSV columns
the tool reads (``columns``), and ``load_scenario`` (``scenario``), which returns either kind."""
from cdpm_nlp.model.platform import BodyCable, BodyRobot
from cdpm_nlp.model.robot import Cable, InverseSettings, Robot, Scenario, WorkspaceGrid
from cdpm_nlp.model.scenario import load_scenario, parse_scenario

__all__ = ["BodyCable", "BodyRobot", "Cable", "InverseSettings", "Robot", "Scenario", "WorkspaceGrid",
           "load_scenario", "parse_scenario"]
