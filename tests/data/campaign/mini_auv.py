"""A small AUV plugin for the campaign tests: safety, waypoints, surfacing, a latched abort.

Deliberately tiny (the real plugins live in plugins/auv.py); it talks to the simulator only
through the Vehicle interface and reads every mission parameter from the blackboard.
"""

from bt_interp import Status
from bt_interp.campaign import run_property

ABORT = "mission_aborted"


def register(reg):
    @reg.condition("MiniMissionNotAborted")
    def mission_not_aborted(blackboard) -> bool:
        return not blackboard.get(ABORT, False)

    @reg.condition("MiniVehicleHealthy")
    def vehicle_healthy(vehicle, blackboard) -> bool:
        return (not vehicle.leak and vehicle.prop_ok and vehicle.actuator_ok and vehicle.can_ascend
                and vehicle.can_descend and vehicle.depth <= blackboard.get("max_depth", 20.0))

    @reg.action("MiniSetMissionAbort")
    def set_mission_abort(blackboard) -> bool:
        blackboard[ABORT] = True
        return True

    @reg.action("MiniDropWeight")
    def drop_weight(vehicle) -> bool:
        vehicle.drop_weight()
        return True

    @reg.action("MiniSurfaceAndWait")
    def surface_and_wait(vehicle):
        # an aborted vehicle surfaces and stays there until recovered: never SUCCESS
        vehicle.surface()
        while True:
            yield

    @reg.action("MiniGoToWaypoint")
    def go_to_waypoint(vehicle, blackboard, index: int):
        wps = blackboard["waypoints"]
        if index >= len(wps) or blackboard.get("reached", 0) > index:
            return True       # done already: the reactive root re-ticks finished legs
        x, y = wps[index]
        vehicle.go_to(x, y, depth=blackboard.get("target_depth", 5.0))
        try:
            while vehicle.distance_to(x, y) > blackboard.get("waypoint_tolerance", 1.5):
                yield
            blackboard["reached"] = index + 1
            return True
        finally:
            vehicle.hold()

    @reg.action("MiniSurface")
    def surface(vehicle):
        vehicle.surface()
        while not vehicle.at_surface:
            yield
        return True

    register_hazards(reg)


@run_property("stays_near_ship", description="the vehicle never goes further than 500 m from the ship")
def stays_near_ship(run):
    far = [s for s in run.samples if (s["x"] ** 2 + s["y"] ** 2) ** 0.5 > 500]
    return (not far, f"{len(far)} samples further than 500 m") if far else True


def register_hazards(reg):
    """Leaves that misbehave once a leak is injected: for the crash / hang / lost-worker tests."""
    import os

    @reg.action("MiniHazard")
    def hazard(vehicle, mode: str):
        if not vehicle.leak:
            return True
        if mode == "exit":
            os._exit(3)               # the worker process dies
        if mode == "hang":
            while True:               # a tick that never returns
                pass
        raise RuntimeError("boom")    # a plugin error: the node fails, the run goes on
