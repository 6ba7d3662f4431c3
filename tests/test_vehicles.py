"""highway-env vehicles driven by the IDM+/IDMTS law."""

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.kinematics import Vehicle

import idmts_env  # noqa: F401 - registers ids
from idmts_env.models import DriverParams, acceleration
from idmts_env.vehicles import (
    DriverVehicle,
    IDMPlusVehicle,
    IDMTSVehicle,
    NGSIMIDMTSVehicle,
    population_class,
)

warnings.filterwarnings("ignore", category=DeprecationWarning)


def _road(lanes=1, seed=0):
    return Road(network=RoadNetwork.straight_road_network(lanes, speed_limit=40),
                np_random=np.random.default_rng(seed))


def _pair(driver, leader_speed=20.0, gap=60.0, v=20.0, cls=IDMTSVehicle, demand=0.0):
    road = _road()
    lane = road.network.get_lane(("0", "1", 0))
    follower = cls(road, lane.position(100.0, 0), 0.0, v, driver=driver,
                   enable_lane_change=False, demand=demand)
    leader = Vehicle(road, lane.position(100.0 + gap + Vehicle.LENGTH, 0), 0.0, leader_speed)
    road.vehicles += [follower, leader]
    return road, follower, leader


def _run(road, seconds, dt=0.1):
    for _ in range(int(round(seconds / dt))):
        road.act()
        road.step(dt)


P = dict(a=1.0, b=1.5, s0=2.0, v0=30.0, T=1.2, gamma=3.0)


@pytest.mark.parametrize("delta,demand,expected", [
    # closed forms at v = 20 m/s (README, distraction): BAR s = vT / ((1-delta)^(1/gamma) - demand);
    # CFR (IDM+) s = s0 + vT where the BAR term stays positive
    (0.8, 0.0, 24.0 / 0.2 ** (1 / 3)),
    (0.8, 0.3, 24.0 / (0.2 ** (1 / 3) - 0.3)),
    (0.2, 0.0, 2.0 + 24.0),
    (0.2, 0.3, 24.0 / (0.8 ** (1 / 3) - 0.3)),
])
def test_steady_gap_behind_constant_leader_matches_closed_form(delta, demand, expected):
    road, f, leader = _pair(DriverParams(delta=delta, **P), gap=50.0, demand=demand)
    _run(road, 400.0)
    assert abs(f.speed - 20.0) < 0.05
    assert abs(f.gap - expected) / expected < 0.02
    # the gap is bumper to bumper: centre distance minus one length (both 5 m)
    centre = leader.position[0] - f.position[0]
    assert math.isclose(f.gap, centre - 5.0, abs_tol=0.3)  # 0.3 m: one step of travel


def test_exposes_regime_ts_gap_ttc():
    d = DriverParams(delta=0.8, **P)
    road, f, leader = _pair(d, leader_speed=15.0, gap=30.0, v=20.0)
    road.act()
    s = leader.position[0] - f.position[0] - 5.0
    assert math.isclose(f.gap, s)
    assert math.isclose(f.ttc, s / 5.0)
    assert math.isclose(f.task_saturation, 20.0 * 1.2 / s)
    a_ref = float(acceleration("idmts", s, 20.0, 5.0, d))
    assert math.isclose(f.commanded_acceleration, max(a_ref, -f.MAX_BRAKING))
    assert f.regime in (1, 2)


def test_idm_plus_has_no_bar():
    road, f, _ = _pair(DriverParams(delta=0.8, **P), gap=20.0, cls=IDMPlusVehicle, demand=2.0)
    for _ in range(50):
        road.act()
        assert f.regime in (0, 1)
        road.step(0.1)


def test_speed_never_negative_and_stops_behind_stopped_leader():
    road, f, leader = _pair(DriverParams(delta=0.5, **P), leader_speed=0.0, gap=40.0, v=25.0)
    speeds = []
    for _ in range(300):
        road.act()
        road.step(0.1)
        speeds.append(f.speed)
    assert min(speeds) >= 0.0
    assert f.speed == 0.0
    assert np.isfinite(f.position).all()


def test_mobil_predicts_neighbour_with_its_own_parameters():
    road = _road(lanes=2)
    lane = road.network.get_lane(("0", "1", 0))
    pa = DriverParams(delta=0.1, **P)
    pb = DriverParams(a=2.5, b=3.0, s0=4.0, v0=25.0, T=2.0, delta=0.7, gamma=2.0)
    a = IDMTSVehicle(road, lane.position(50, 0), 0, 20.0, driver=pa)
    b = IDMTSVehicle(road, lane.position(100, 0), 0, 22.0, driver=pb, demand=0.2)
    c = Vehicle(road, lane.position(140, 0), 0, 18.0)
    road.vehicles += [a, b, c]
    s = 140 - 100 - 5.0
    got = a.acceleration(ego_vehicle=b, front_vehicle=c)
    want = float(acceleration("idmts", s, 22.0, 4.0, pb, demand=0.2))
    assert math.isclose(got, want, rel_tol=1e-12)
    assert not math.isclose(got, float(acceleration("idmts", s, 22.0, 4.0, pa)))
    # a stock vehicle is predicted with the asking driver's parameters and its target speed
    stock = IDMVehicle(road, lane.position(100, 0), 0, 22.0, target_speed=24.0)
    got = a.acceleration(ego_vehicle=stock, front_vehicle=c)
    assert math.isclose(got, float(acceleration("idmts", s, 22.0, 4.0, pa.replace(v0=24.0))))
    assert a.acceleration(ego_vehicle=None) == 0.0


def test_parameters_are_per_instance_and_randomize_respects_presets():
    road = _road(seed=1)
    lane = road.network.get_lane(("0", "1", 0))
    v1 = IDMTSVehicle(road, lane.position(10, 0), 0, 20.0)
    v2 = IDMTSVehicle(road, lane.position(60, 0), 0, 20.0)
    v1.randomize_behavior()
    v2.randomize_behavior()
    assert v1.driver != v2.driver
    pop = IDMTSVehicle.get_population()
    assert pop.name == "ngsim_i80"
    lo, hi = pop.bounds["v0"]
    assert lo <= v1.driver.v0 <= hi
    assert v1.target_speed == v1.driver.v0  # v0 from the population, not the spawn speed
    preset = DriverParams(delta=0.3, **P)
    v3 = IDMTSVehicle(road, lane.position(120, 0), 0, 20.0, driver=preset)
    v3.randomize_behavior()
    assert v3.driver is preset
    copy = IDMTSVehicle.create_from(v3)
    assert copy.driver is preset
    assert not hasattr(IDMTSVehicle, "delta") and IDMVehicle.DELTA == 4.0


def test_population_binding_and_dotted_paths():
    cls = population_class("simulator_normal_idmts")
    assert issubclass(cls, IDMTSVehicle)
    assert cls.get_population().name == "simulator_normal_idmts"
    assert population_class("simulator_normal_idmplus").MODEL == "idm+"
    from highway_env import utils
    assert utils.class_from_path("idmts_env.vehicles.IDMTSVehicle__ngsim_i80").MODEL == "idmts"
    assert utils.class_from_path("idmts_env.vehicles.NGSIMIDMTSVehicle") is NGSIMIDMTSVehicle
    with pytest.raises(ValueError, match="idmts"):
        population_class("ngsim_i80_idmplus", model="idmts")


@pytest.mark.parametrize("env_id", ["highway-v0", "merge-v0", "roundabout-v0",
                                    "intersection-v0"])
def test_stock_environments_run_with_dotted_path(env_id):
    env = gym.make(env_id, config={"other_vehicles_type": "idmts_env.vehicles.IDMTSVehicle",
                                   **({"vehicles_count": 8} if env_id == "highway-v0" else {})})
    obs, _ = env.reset(seed=0)
    regimes, ts = [], []
    for _ in range(4):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs)) and np.isfinite(r)
        for v in env.unwrapped.road.vehicles:
            if isinstance(v, DriverVehicle) and v.regime >= 0:  # -1: spawned, not acted yet
                regimes.append(v.regime)
                ts.append(v.task_saturation)
                assert v.speed >= 0.0
        if term or trunc:
            break
    assert regimes and set(regimes) <= {0, 1, 2}
    assert np.all(np.isfinite(ts)) and min(ts) >= 0.0
    env.close()


def test_stock_highway_reproducible():
    def run():
        env = gym.make("highway-v0", config={
            "other_vehicles_type": "idmts_env.vehicles.IDMTSVehicle", "vehicles_count": 8,
            "simulation_frequency": 5})
        env.reset(seed=3)
        out = [env.step(1)[0] for _ in range(3)]
        drivers = [v.driver.to_dict() for v in env.unwrapped.road.vehicles
                   if isinstance(v, DriverVehicle)]
        return np.array(out), drivers
    a, da = run()
    b, db = run()
    assert np.array_equal(a, b) and da == db
