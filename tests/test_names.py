"""ddtp.names: the names the stages share, each built in one place."""

from __future__ import annotations

from ddtp.names import AXES, a_max_tag, checkpoint_name, ilc_run_label


def test_the_shared_names():
    assert AXES == ("x", "y")
    assert checkpoint_name("nl2", 3) == "nl2_gen3"  # models/ann/nl2_gen3, train_nl2_gen3.json
    assert a_max_tag(1.0) == "a_max_1" and a_max_tag(0.1) == "a_max_0.1"  # dvc.yaml's a_max_${item}
    assert ilc_run_label("nl1", "stage1", 0.5) == "nl1/stage1/c0.5"
