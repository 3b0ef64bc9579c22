"""Robot descriptions: every kind of bad input gets one readable message naming file, line and field."""

import copy
import time

import numpy as np
import pytest
import yaml

import cdprkit

VALID = {
    "name": "test-robot",
    "cables": [
        {"name": f"c{i + 1}", "anchor": list(a), "platform": list(b)}
        for i, (a, b) in enumerate(
            zip(
                [(4, 3, 3), (4, -3, 3), (-4, -3, 3), (-4, 3, 3), (4, 3, 0), (4, -3, 0), (-4, -3, 0), (-4, 3, 0)],
                [(0.2, 0.2, -0.1), (0.2, -0.2, -0.1), (-0.2, -0.2, -0.1), (-0.2, 0.2, -0.1),
                 (0.2, 0.2, 0.1), (0.2, -0.2, 0.1), (-0.2, -0.2, 0.1), (-0.2, 0.2, 0.1)],
            )
        )
    ],
    "workspace": {
        "position_min": [-1, -1, 0.5],
        "position_max": [1, 1, 2.5],
        "rotation_min_deg": [-10, -10, -10],
        "rotation_max_deg": [10, 10, 10],
    },
}


def load(tmp_path, data=None, text=None):
    path = tmp_path / "robot.yaml"
    path.write_text(text if text is not None else yaml.safe_dump(data, sort_keys=False))
    return cdprkit.Geometry.from_yaml(path)


def problems(tmp_path, data=None, text=None) -> str:
    with pytest.raises(cdprkit.GeometryError) as info:
        load(tmp_path, data, text)
    message = str(info.value)
    assert "robot.yaml" in message and "Traceback" not in message
    return message


def mutate(change):
    data = copy.deepcopy(VALID)
    change(data)
    return data


def test_valid_file_loads_with_defaults(tmp_path):
    geometry = load(tmp_path, VALID)
    assert geometry.frame == "world"
    assert geometry.cable_length_tolerance == 0.0
    assert geometry.cable_names[0] == "c1"
    nameless = mutate(lambda d: [c.pop("name") for c in d["cables"]])
    assert load(tmp_path, nameless).cable_names == tuple(f"cable_{i}" for i in range(1, 9))


@pytest.mark.parametrize(
    "change, expected",
    [
        (lambda d: d.pop("name"), "missing required key 'name'"),
        (lambda d: d.update(name="IPAnema 3"), "name: 'IPAnema 3' must be lowercase"),
        (lambda d: d.pop("workspace"), "missing required key 'workspace'"),
        (lambda d: d["cables"][3].pop("anchor"), "cables[3]: missing required key 'anchor'"),
        (lambda d: d["cables"][3].update(anchor=[1, 2]), "cables[3].anchor: expected a list of 3 numbers"),
        (lambda d: d["cables"][2].update(platform="0 0 0"), "cables[2].platform: expected a list of 3 numbers"),
        (lambda d: d["cables"][1].update(anchor=[1, "x", 2]), "cables[1].anchor: expected numbers"),
        (lambda d: d["cables"][5].update(anchor=[1, float("nan"), 2]), "cables[5].anchor: NaN or infinite"),
        (lambda d: d["cables"][5].update(platform=[float("inf"), 0, 0]), "cables[5].platform: NaN or infinite"),
        (lambda d: d["cables"][4].update(name="c1"), "cables[4].name: duplicate cable name 'c1'"),
        (lambda d: d.update(cables=d["cables"][:5]), "cables: 5 cables given, at least 6"),
        (lambda d: d["workspace"].update(position_min=[2, -1, 0.5]), "workspace.position_min[0]: 2 is greater than"),
        (lambda d: d["workspace"].update(rotation_max_deg=[10, -20, 10]), "workspace.rotation_min_deg[1]: -10 is greater"),
        (lambda d: d["workspace"].update(rotation_max_deg=[10, 95, 10]), "middle XYZ angle must lie strictly inside"),
        (lambda d: d.update(cable_length_tolerance=-0.1), "cable_length_tolerance: expected a finite number >= 0"),
        (lambda d: d.update(cabels=[]), "cabels: unknown key"),
        (lambda d: d["cables"][0].update(anchr=[0, 0, 0]), "cables[0].anchr: unknown key"),
        (
            lambda d: d["cables"][6].update(anchor=[4, 3, 3], platform=[0.2, 0.2, -0.1]),
            "cables[6]: cable 'c7' repeats cable 'c1' (cables[0]): same anchor [4.0, 3.0, 3.0] and same platform point",
        ),
        (
            lambda d: [c.update(anchor=[1.0 * i, 0.0, 3.0]) for i, c in enumerate(d["cables"])],
            "cables: all anchors are collinear",
        ),
        (
            lambda d: [c.update(platform=[0.1 * i, 0.2 * i, 0.0]) for i, c in enumerate(d["cables"])],
            "cables: all platform points are collinear",
        ),
    ],
)
def test_each_problem_is_named(tmp_path, change, expected):
    assert expected in problems(tmp_path, mutate(change))


def test_message_gives_the_yaml_line(tmp_path):
    text = yaml.safe_dump(mutate(lambda d: d["cables"][3].update(anchor=[1, 2])), sort_keys=False,
                          default_flow_style=None)
    line = next(i for i, l in enumerate(text.splitlines(), 1) if "anchor: [1, 2]" in l)
    assert f"robot.yaml:{line}: cables[3].anchor:" in problems(tmp_path, text=text)


def test_every_problem_is_reported_at_once(tmp_path):
    data = mutate(lambda d: (d.pop("name"), d["cables"][0].update(anchor=[0, 0])))
    message = problems(tmp_path, data)
    assert "missing required key 'name'" in message and "cables[0].anchor" in message


@pytest.mark.parametrize(
    "text, expected",
    [
        ("name: x\ncables: [\n", "invalid YAML"),
        ("- just\n- a list\n", "expected a mapping"),
        ("", "expected a mapping"),
        ("name: a\n  bad: indentation\n", "robot.yaml:2: invalid YAML"),
    ],
)
def test_malformed_yaml(tmp_path, text, expected):
    assert expected in problems(tmp_path, text=text)


def test_missing_and_binary_files(tmp_path):
    with pytest.raises(cdprkit.GeometryError, match="cannot read file"):
        cdprkit.Geometry.from_yaml(tmp_path / "nope.yaml")
    (tmp_path / "robot.yaml").write_bytes(b"\xff\xfe\x00binary")
    with pytest.raises(cdprkit.GeometryError, match="not a UTF-8"):
        cdprkit.Geometry.from_yaml(tmp_path / "robot.yaml")


def test_building_from_code_is_checked_too():
    good = cdprkit.Geometry.from_yaml_text(yaml.safe_dump(VALID))
    with pytest.raises(cdprkit.GeometryError, match="all anchors are collinear"):
        cdprkit.Geometry(
            name="x",
            anchors=[good.anchors[0]] * 8,
            platform_points=good.platform_points,
            workspace=good.workspace,
        )
    with pytest.raises(cdprkit.GeometryError, match="repeats cable 'cable_1'"):
        cdprkit.Geometry(name="x", anchors=np.vstack([good.anchors[:7], good.anchors[:1]]),
                         platform_points=np.vstack([good.platform_points[:7], good.platform_points[:1]]),
                         workspace=good.workspace)


def test_shared_anchors_are_valid_when_platform_points_differ(tmp_path):
    # Pairs of cables leave the same anchor for different platform points (NIST RoboCrane's layout).
    data = mutate(lambda d: [d["cables"][2 * k + 1].update(anchor=list(d["cables"][2 * k]["anchor"])) for k in range(4)])
    geometry = load(tmp_path, data)
    assert len(np.unique(geometry.anchors, axis=0)) == 4


def test_shared_platform_points_are_valid(tmp_path):
    data = mutate(lambda d: [d["cables"][k + 4].update(platform=list(d["cables"][k]["platform"])) for k in range(4)])
    assert len(np.unique(load(tmp_path, data).platform_points, axis=0)) == 4


def test_repeated_cable_names_both_cables(tmp_path):
    data = mutate(lambda d: d["cables"][5].update(anchor=list(d["cables"][2]["anchor"]), platform=list(d["cables"][2]["platform"])))
    message = problems(tmp_path, data)
    assert "cables[5]: cable 'c6' repeats cable 'c3' (cables[2])" in message
    assert "robot.yaml:" + str(_line_of(yaml.safe_dump(data, sort_keys=False), 5)) in message


def _line_of(text: str, cable: int) -> int:
    """1-based line where the cable-th list entry under `cables:` starts in a safe_dump text."""
    starts = [i for i, line in enumerate(text.splitlines(), 1) if line.startswith("- name:")]
    return starts[cable]


def billion_laughs(top: str) -> str:
    """A short YAML text whose aliases expand to 7**9 (40 million) copies of one mapping under `top`."""
    lines = ["name: laughs", "l0: &l0 {anchor: [0, 0, 0], platform: [0, 0, 0]}"]
    for k in range(1, 10):
        lines.append(f"l{k}: &l{k} [" + ", ".join([f"*l{k - 1}"] * 7) + "]")
    lines.append(f"{top}: *l9")
    return "\n".join(lines) + "\n"


def test_yaml_aliases_are_refused_at_once(tmp_path):
    start = time.perf_counter()
    message = problems(tmp_path, text=billion_laughs("cables"))
    assert time.perf_counter() - start < 5.0  # generous; it takes milliseconds (the unguarded file ran > 30 s)
    assert "robot.yaml:3: invalid YAML: YAML aliases (*l0) are not allowed" in message
    # Even one harmless alias is refused: the rule is simple and the files never need them.
    text = yaml.safe_dump(VALID, sort_keys=False).replace("name: test-robot", "name: &n test-robot\ndescription: *n")
    assert "aliases (*n) are not allowed" in problems(tmp_path, text=text)


def test_pipeline_aliases_are_refused(tmp_path):
    from cdprkit.train.params import parse_pipeline

    with pytest.raises(cdprkit.PipelineError, match=r"pipe.yaml:3: invalid YAML: YAML aliases \(\*l0\)"):
        parse_pipeline(billion_laughs("train"), tmp_path / "pipe.yaml")


def test_oversized_files_are_refused(tmp_path):
    path = tmp_path / "robot.yaml"
    path.write_text("# " + "x" * (5 * 1024 * 1024) + "\n")
    with pytest.raises(cdprkit.GeometryError, match="more than the .* a cdprkit YAML file may have"):
        cdprkit.Geometry.from_yaml(path)
