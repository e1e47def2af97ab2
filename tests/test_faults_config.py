"""``[faults]``: loading from TOML and ``--set``, one-line errors naming the key, how the
per-message overrides resolve, and the wiring: no wrapper without a frame fault, one shared
injector pumped first at 1 kHz with one."""

import tomllib
from contextlib import ExitStack

import pytest

from hil.can.bus import LockstepBus, lockstep_bus
from hil.can.faulty_bus import FaultyBus, FrameFaults
from hil.errors import ParameterError, ScenarioError
from hil.scenario.faults import FaultsSection
from hil.scenario.loader import load_scenario
from hil.scenario.sections import Scenario
from hil.scenario.toml_io import load_typed
from hil.sim.node import PRIORITY, build_node, make_injector
from hil.world.plant_faults import PlantFaults, SlipPatch, VoltageDrop

FAULTS_TOML = """
name = "faulty"
[faults]
drop = 0.1
jitter_ms = 5.0
messages = ["WheelSpeedCmd", "PoseMeasurement"]
per_message = [{message = "PoseMeasurement", drop = 0.3}, {message = "MotorStatus", bitflip = 0.01}]
bus_off = [[3.0, 3.5]]
pose_dropouts = [[5.0, 7.0]]
pose_outlier_probability = 0.05
slip_patch = [1.0, -0.5, 2.0, 0.5, 0.05]
motor_voltage_drop = [4.0, 6.0]
encoder_glitch_probability = 0.001
encoder_glitch_ticks = 4
"""


def test_a_faults_table_loads_and_prints_back_equal(tmp_path):
    path = tmp_path / "faulty.toml"
    path.write_text(FAULTS_TOML)
    scenario = load_scenario(str(path))
    faults = scenario.faults
    assert (faults.drop, faults.jitter_ms, faults.bus_off) == (0.1, 5.0, ((3.0, 3.5),))
    assert faults.per_message[0].message == "PoseMeasurement"
    assert faults.per_message[0].drop == 0.3 and faults.per_message[0].jitter_ms is None
    assert faults.plant_faults() == PlantFaults(
        SlipPatch(1.0, -0.5, 2.0, 0.5, 0.05), VoltageDrop(4.0, 6.0), 0.001, 4
    )
    assert load_typed(Scenario, tomllib.loads(scenario.to_toml())) == scenario


def test_overrides_set_faults_from_the_command_line():
    s = load_scenario(
        "default",
        [
            "faults.drop=0.1",
            "faults.bus_off=[[1.0, 1.5]]",
            'faults.per_message=[{message = "WheelSpeedCmd", delay_ms = 2}]',
            "faults.motor_voltage_drop=[2, 6]",
        ],
    )
    assert s.faults.drop == 0.1 and s.faults.bus_off == ((1.0, 1.5),)
    assert s.faults.per_message[0].delay_ms == 2.0
    assert s.faults.plant_faults().voltage_drop == VoltageDrop(2.0, 6.0)


def test_per_message_entries_override_the_messages_they_name():
    faults = load_typed(FaultsSection, tomllib.loads(FAULTS_TOML)["faults"])
    per_message, default = faults.frame_faults()
    assert default == FrameFaults()  # ``messages`` selects: the others have no fault
    assert per_message["WheelSpeedCmd"] == FrameFaults(drop=0.1, jitter=0.005)
    assert per_message["PoseMeasurement"] == FrameFaults(drop=0.3, jitter=0.005)
    # not selected by ``messages``: only what its entry says
    assert per_message["MotorStatus"] == FrameFaults(bitflip=0.01)
    everything = FaultsSection(duplicate=0.2, per_message=faults.per_message[:1])
    per_message, default = everything.frame_faults()
    assert default == FrameFaults(duplicate=0.2)
    assert per_message["PoseMeasurement"] == FrameFaults(drop=0.3, duplicate=0.2)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("faults.drop=1.5", r"faults.drop must be in \[0, 1\], got 1.5"),
        ("faults.jitter_ms=-2", r"faults.jitter_ms must be >= 0 ms, got -2"),
        ("faults.dorp=0.1", r"unknown key 'faults.dorp' \(did you mean 'faults.drop'\?\)"),
        (
            'faults.messages=["WheelSpeedCmnd"]',
            r"faults.messages: unknown message 'WheelSpeedCmnd' \(did you mean 'WheelSpeedCmd'\?\)",
        ),
        (
            'faults.per_message=[{message = "PoseMeasurement", reorder = 2}]',
            r"faults.per_message\[0\]: faults.per_message.PoseMeasurement.reorder must be in "
            r"\[0, 1\], got 2",
        ),
        (
            'faults.per_message=[{message = "EStop"}, {message = "EStop", drop = 1}]',
            r"faults.per_message names \['EStop'\] more than once",
        ),
        ("faults.bus_off=[[2.0, 1.0]]", r"faults.bus_off window \[2.0, 1.0\] s must have"),
        ('faults.bus_off_nodes=["GATEWAY"]', r"faults.bus_off_nodes: 'GATEWAY' is not a DBC"),
        ("faults.pose_dropouts=[[-1, 1]]", r"faults.pose_dropouts window \[-1.0, 1.0\] s"),
        ("faults.pose_outlier_probability=-0.1", r"faults.pose_outlier_probability must be"),
        ("faults.slip_patch=[1, 0, 0, 1, 0.1]", r"faults.slip_patch must be .* x_min < x_max"),
        ("faults.slip_patch=[0, 0, 1, 1]", r"faults.slip_patch must be a list of 5 values"),
        ("faults.motor_voltage_drop=[1.0, -6]", r"faults.motor_voltage_drop voltage must be"),
        ("faults.encoder_glitch_probability=0.1", r"faults.encoder_glitch_ticks must be >= 1"),
    ],
)
def test_bad_faults_are_one_line_errors_naming_the_key(override, message):
    with pytest.raises(ScenarioError, match=rf"^(default|--set): {message}") as info:
        load_scenario("default", [override])
    assert "\n" not in str(info.value)


def test_the_ideal_plant_refuses_a_slip_patch_when_the_run_is_built(request):
    scenario = load_scenario("paper-fig4", ["faults.slip_patch=[0, 0, 1, 1, 0.1]"])
    with ExitStack() as stack, pytest.raises(ParameterError, match=r"faults\.slip_patch needs"):
        build_node(scenario, ["sim"], lambda: lockstep_bus(request.node.name), stack)


def _buses(node):
    return [ecu.bus for ecu in node.ecus]


def test_without_frame_faults_no_bus_is_wrapped_and_nothing_is_pumped(request):
    # world faults alone leave the buses as they are
    scenario = load_scenario("paper-fig4", ["faults.pose_dropouts=[[1, 2]]"])
    assert make_injector(scenario.faults, None, None) is None
    with ExitStack() as stack:
        node = build_node(scenario, ["tracker", "sim"], lambda: lockstep_bus(request.node.name),
                          stack)  # fmt: skip
        assert node.injector is None
        assert all(type(bus) is LockstepBus for bus in _buses(node))
        assert "faults" not in [task.name for task in node.tasks()]
        assert node.sensor.sensor.dropouts == ((1.0, 2.0),)


def test_with_frame_faults_every_ecu_sends_through_one_injector_pumped_first(request, tmp_path):
    scenario = load_scenario("paper-fig4", ["faults.drop=0.05"])
    with ExitStack() as stack:
        node = build_node(scenario, ["tracker", "sim"], lambda: lockstep_bus(request.node.name),
                          stack, frames_path=tmp_path / "frames.blf")  # fmt: skip
        buses = _buses(node)
        assert all(isinstance(bus, FaultyBus) and bus.injector is node.injector for bus in buses)
        assert [bus.node for bus in buses] == ["TRACKER", "MOTOR", "SENSOR"]
        tasks = {task.name: task for task in node.tasks()}
        assert tasks["faults"].rate_hz == scenario.firmware.rate_hz
        assert tasks["faults"].priority == min(PRIORITY.values())
