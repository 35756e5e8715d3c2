"""The MAVLink backend: fly trees on an ArduSub vehicle (BlueROV2, BlueOS) or on the
simulator served over MAVLink (``btrun serve-sim``).  Needs pymavlink (``pip install
'bt_interp[mavlink]'``).  See docs/mavlink.md.

    from bt_interp.backends.mavlink import MavlinkBackend, load_vehicle_config
    backend = MavlinkBackend("tcp:127.0.0.1:5760", load_vehicle_config("bluerov.yaml"), scenario)
    tree = bt_interp.load(path, registry=reg, backend=backend.vehicle, clock=backend.clock)
"""

from .config import Actuator, VehicleConfig, from_dict, load_vehicle_config
from .link import Link
from .server import SimServer, serve_sim
from .vehicle import MavlinkBackend, MavlinkClock, MavlinkVehicle, create_backend

__all__ = ["MavlinkBackend", "MavlinkVehicle", "MavlinkClock", "Link", "VehicleConfig", "Actuator",
           "load_vehicle_config", "from_dict", "SimServer", "serve_sim", "create_backend"]
