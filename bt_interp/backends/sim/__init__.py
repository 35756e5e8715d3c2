"""The built-in AUV simulator backend (``btrun ... --sim``).

    from bt_interp.backends.sim import Simulator, load_scenario
    sim = Simulator(load_scenario("nominal"), seed=1)
    tree = load("trees/auv_mission.xml", registry=reg, backend=sim.vehicle, clock=sim.clock,
                blackboard=sim.mission)
    tree.run(rate=10, max_ticks=50_000)   # each tick's clock.sleep(0.1) steps the simulated world

Modules: `scenario` (YAML files, schema, survey patterns), `world` (seabed,
ship, obstacles, anomaly), `vehicle` (the `Vehicle` implementation),
`events` (conditions, operator messages and comms, faults), `simulator`
(the step).
"""

from .scenario import (FAULT_KINDS, SCENARIO_DIR, Scenario, lawnmower, load_scenario, loads_scenario,
                       scenario_from_dict, shipped_scenarios, survey_waypoints)
from .simulator import SimClock, Simulator, create
from .vehicle import VehicleParams
from .vehicle import SimVehicle
from .world import AnalyticBathymetry, GridBathymetry, World

__all__ = ["Simulator", "SimClock", "SimVehicle", "VehicleParams", "create", "Scenario", "load_scenario",
           "loads_scenario", "scenario_from_dict", "shipped_scenarios", "survey_waypoints", "lawnmower",
           "World", "AnalyticBathymetry", "GridBathymetry", "FAULT_KINDS", "SCENARIO_DIR"]
