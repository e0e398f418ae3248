"""The yardstick's workload: a fixed computation that does what it says, the same every run."""

import mujoco
import numpy as np

from pbi.bench import yardstick


def test_the_workload_brings_the_arm_tip_to_its_target_and_repeats_exactly():
    model = mujoco.MjModel.from_xml_string(yardstick._ARM_XML)
    data = mujoco.MjData(model)
    assert model.nv == 7
    first = yardstick._workload(model, data, 60)
    np.testing.assert_allclose(data.site_xpos[0], [0.3, 0.2, 0.6], atol=1e-6)
    assert yardstick._workload(model, data, 60) == first  # the same computation each time


def test_measure_reports_the_median_of_its_repetitions():
    y = yardstick.measure(repeats=3)
    assert y.repeats == 3 and y.ms > 0.0
    model = mujoco.MjModel.from_xml_string(yardstick._ARM_XML)
    assert y.checksum == yardstick._workload(model, mujoco.MjData(model), yardstick.STEPS)
