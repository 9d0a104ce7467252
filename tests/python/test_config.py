# SPDX-License-Identifier: MIT
"""`qimu config`: its options and defaults are qimu_cf_config_f32's, its refusals one line.
(make test-config-q30 compares its output with the library's conversion, field by field.)"""
import re
from pathlib import Path

import pytest

from qimu import config
from test_cli_faults import one_line_error, qimu

REPO = Path(__file__).resolve().parents[2]


def c_fields(struct: str) -> "list[str]":
    header = (REPO / "lib/include/qimu/cf_config.h").read_text()
    body = re.search(r"typedef struct \{(.*?)\} " + struct + ";", header, re.S).group(1)
    body = re.sub(r"/\*.*?\*/", "", body, flags=re.S)
    return re.findall(r"(\w+);", body)


def test_every_float_field_is_an_option_in_the_struct_order():
    fields = [f for f in c_fields("qimu_cf_config_f32") if f not in ("earth_frame", "alignment")]
    assert [f.name for f in config.FIELDS] == fields


def test_the_defaults_are_the_c_defaults():
    source = (REPO / "lib/src/cf_config.c").read_text()
    for f in config.FIELDS:
        m = re.search(r"cfg->" + f.name + r" = ([^;]+);", source)
        literal = m.group(1).replace("f", "").replace(" ", "").replace("deg", config.DEG)
        assert float(config.value_of(literal)) == float(config.value_of(f.default)), f.name


@pytest.mark.parametrize("args,message", [
    (["--tau-accel-s", "-1"], "--tau-accel-s -1: must be above 0"),
    (["--sample-rate-hz", "1e6"], "--sample-rate-hz 1e+06: must be above 0 and at most 100000"),
    (["--q30", "--max-gap-s", "2"], "--max-gap-s: must be below 1 s"),
    (["--bias-tau-motion-s", "1"], "must be 0 or at least --tau-accel-s"),
    (["--name", "2x"], "--name '2x': not a C identifier"),
    (["-o", "x.c"], "the name must end in .h"),
])
def test_a_refused_configuration_is_one_line(args, message):
    assert message in one_line_error(qimu("config", *args), "config")


def test_q30_output_is_one_initializer(tmp_path):
    r = qimu("config", "--q30", "--sample-rate-hz", "200", "-o", tmp_path / "c.h")
    assert r.returncode == 0, r.stderr
    text = (tmp_path / "c.h").read_text()
    assert text.count("static const qimu_cf_config_q30 cf_config_q30 = {") == 1
    assert "}, 21474836u, " in text  # dt: 2^32 / 200, rounded in float as C does
