"""Bad Lanelet2 / CommonRoad input and missing optional packages: errors that name the file
(or the extra), through the readers, the Planner and ``ssti-plan map info``."""

from __future__ import annotations

import builtins
import json
from pathlib import Path

import pytest

from ssti_plan.cli import main
from tests.interop.data import (
    HAVE_COMMONROAD,
    HAVE_LANELET2,
    requires_commonroad,
    requires_lanelet2,
)

OSM_NO_LANELET = """<?xml version="1.0" encoding="UTF-8"?>
<osm version="0.6" generator="test">
  <node id="1" lat="49.0" lon="8.4"/>
  <node id="2" lat="49.0001" lon="8.4"/>
  <way id="3"><nd ref="1"/><nd ref="2"/><tag k="type" v="line_thin"/></way>
</osm>
"""


@pytest.fixture
def truncated_osm(tmp_path: Path, mapping_example: Path) -> Path:
    p = tmp_path / "truncated.osm"
    p.write_bytes(mapping_example.read_bytes()[:3000])   # cut inside an element
    return p


@pytest.fixture
def truncated_xml(tmp_path: Path, commonroad_files: list[Path]) -> Path:
    p = tmp_path / "truncated.xml"
    p.write_bytes(commonroad_files[0].read_bytes()[:5000])
    return p


def test_format_is_found_by_extension_and_content(tmp_path: Path) -> None:
    from ssti_plan.interop import map_format

    (tmp_path / "a.osm").write_text(OSM_NO_LANELET)
    (tmp_path / "osm_named.txt").write_text(OSM_NO_LANELET)
    (tmp_path / "b.xml").write_text('<?xml version="1.0"?>\n<commonRoad timeStepSize="0.1">')
    (tmp_path / "c.rndf").write_text("RNDF_name\tx\n")
    assert map_format(tmp_path / "a.osm") == "lanelet2"
    assert map_format(tmp_path / "osm_named.txt") == "lanelet2"
    assert map_format(tmp_path / "b.xml") == "commonroad"
    assert map_format(tmp_path / "c.rndf") is None


@requires_lanelet2
def test_truncated_osm_names_the_file_and_line(truncated_osm: Path) -> None:
    from ssti_plan.interop import ImportFileError
    from ssti_plan.interop.lanelet2_map import load_lanelet2

    with pytest.raises(ImportFileError, match=r"truncated\.osm:\d+: not a valid OSM") as err:
        load_lanelet2(truncated_osm)
    assert err.value.file == str(truncated_osm) and err.value.line > 0


@requires_lanelet2
def test_osm_without_lanelets_names_the_file(tmp_path: Path) -> None:
    from ssti_plan.interop import ImportFileError
    from ssti_plan.interop.lanelet2_map import load_lanelet2

    p = tmp_path / "empty.osm"
    p.write_text(OSM_NO_LANELET)
    with pytest.raises(ImportFileError, match=r"empty\.osm:0: no drivable lanelet"):
        load_lanelet2(p)


@requires_commonroad
def test_truncated_commonroad_names_the_file(truncated_xml: Path) -> None:
    from ssti_plan.interop import ImportFileError
    from ssti_plan.interop.commonroad_scenario import load_commonroad_map

    with pytest.raises(ImportFileError, match=r"truncated\.xml:\d+: not a valid CommonRoad"):
        load_commonroad_map(truncated_xml)


@requires_commonroad
def test_xml_that_is_not_commonroad_names_the_file(tmp_path: Path) -> None:
    from ssti_plan.interop import ImportFileError
    from ssti_plan.interop.commonroad_scenario import load_commonroad_map

    p = tmp_path / "other.xml"
    p.write_text('<?xml version="1.0"?>\n<svg><rect/></svg>\n')
    with pytest.raises(ImportFileError, match=r"other\.xml"):
        load_commonroad_map(p)


@pytest.mark.parametrize("module,package", [("lanelet2", "lanelet2"),
                                            ("commonroad", "commonroad-io")])
def test_a_missing_package_names_the_extra(module: str, package: str, tmp_path: Path,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    from ssti_plan.interop import MissingExtraError, load_imported

    real_import = builtins.__import__

    def no_such_module(name, *args, **kwargs):
        if name == module or name.startswith(module + "."):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_such_module)
    p = tmp_path / ("m.osm" if module == "lanelet2" else "m.xml")
    p.write_text(OSM_NO_LANELET if module == "lanelet2" else "<commonRoad/>")
    with pytest.raises(MissingExtraError, match=r"'interop' extra") as err:
        load_imported(p)
    assert err.value.package == package
    # the command line says the same, as a bad-input exit (2), not a crash
    assert main(["map", "info", str(p)]) == 2


@requires_lanelet2
def test_map_info_of_a_broken_osm_exits_2_naming_it(truncated_osm: Path,
                                                   capsys: pytest.CaptureFixture) -> None:
    assert main(["map", "info", "--json", str(truncated_osm)]) == 2
    out, err = capsys.readouterr()
    doc = json.loads(out)
    assert doc["error"]["file"] == str(truncated_osm)
    assert "truncated.osm" in err and "Traceback" not in err


@pytest.mark.skipif(not (HAVE_LANELET2 and HAVE_COMMONROAD),
                    reason='needs the "interop" extra (pip install -e ".[interop]")')
def test_map_info_prints_lanes_neighbours_and_stops(mapping_example: Path,
                                                    commonroad_files: list[Path],
                                                    capsys: pytest.CaptureFixture) -> None:
    peach = next(p for p in commonroad_files if "Peach" in p.name)
    assert main(["map", "info", str(mapping_example), str(peach)]) == 0
    out = capsys.readouterr().out
    assert "Lanelet2 map 'mapping_example'" in out and "CommonRoad map 'USA_Peach-4_8_T-1'" in out
    assert "lane_changes      113" in out
    assert ":traffic_light" in out and ":stop_line" in out
    assert main(["map", "info", "--json", str(mapping_example)]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["lanes"] == 388 and doc["stops_by_reason"] == {"traffic_light": 10}
    lanes = {la["lane"]: la for la in doc["lane_list"]}
    changes = [la for la in lanes.values() if la["left"] and la["left"]["change"]]
    assert changes
    for la in changes:   # a left neighbour that may be changed onto has us on its right
        other = lanes[la["left"]["lane"]]
        assert other["right"] is not None and other["right"]["lane"] == la["lane"]


@requires_lanelet2
def test_planner_loads_an_osm_map(mapping_example: Path) -> None:
    from ssti_plan.api import Planner

    info = Planner().load_map(str(mapping_example))
    assert info.name == "mapping_example"
