"""granmps.check and the case given as a dict: the command's parser, its resolved values with
units and origins, and its error messages, word for word."""

import tomllib

import pytest

import granmps
from conftest import CASE, SOURCE, command


def test_version_is_the_projects():
    # The version is CMake's project version, compiled into the extension.
    cmake = (SOURCE / "CMakeLists.txt").read_text()
    assert f"VERSION {granmps.__version__} " in cmake


def test_resolved_case_has_values_units_and_origins():
    c = granmps.check(CASE, set={"numerics.spacing": 0.004})
    assert c["numerics"]["spacing"] == {"value": 0.004, "unit": "m", "origin": "--set"}
    file_keys = tomllib.loads(CASE.read_text())
    assert c["column"]["length"]["value"] == file_keys["column"]["length"]
    assert c["column"]["length"]["origin"] == "file"
    assert c["column"]["length"]["unit"] == "m"
    # A key the file leaves out carries its default, and says so.
    assert c["numerics"]["courant"]["origin"].startswith("default")
    assert c.value("numerics.spacing") == 0.004
    # The counts and the text are those `granmps check` prints.
    out = command("check", CASE, "--set", "numerics.spacing=0.004").stdout
    assert c.toml in out
    assert f"# {c.material_particles} material particles" in out


def test_a_dict_case_resolves_as_its_file():
    as_dict = tomllib.loads(CASE.read_text())
    from_file = granmps.check(CASE)
    from_dict = granmps.check(as_dict)
    values = lambda c: {t: {k: e["value"] for k, e in keys.items()}  # noqa: E731
                        for t, keys in c.items() if t != "block"}
    assert values(from_dict) == values(from_file)
    assert from_dict.material_particles == from_file.material_particles


def command_error(*args):
    p = command("check", *args, check=False)
    assert p.returncode == 2, p.stderr
    return p.stderr.strip().removeprefix("granmps: error: ")


@pytest.mark.parametrize("overrides, args", [
    ({"column.lenght": 0.1}, ["--set", "column.lenght=0.1"]),        # an unknown key
    ({"column.length": -1}, ["--set", "column.length=-1"]),          # out of range
    ({"material.density": "heavy"}, ["--set", 'material.density="heavy"']),  # wrong type
    ({"numerics.spacing": 0.0}, ["--set", "numerics.spacing=0.0"]),  # a zero spacing
])
def test_a_bad_override_raises_the_commands_message(overrides, args):
    with pytest.raises(granmps.CaseError) as e:
        granmps.check(CASE, set=overrides)
    assert str(e.value) == command_error(CASE, *args)


# Every malformed case file of the C++ suite (the set_* ones need their overrides there).
BAD_CASES = sorted(p.name for p in (SOURCE / "tests" / "bad_cases").glob("*.toml")
                   if not p.name.startswith("set_"))


@pytest.mark.parametrize("name", BAD_CASES)
def test_a_bad_file_raises_the_commands_message(name):
    path = SOURCE / "tests" / "bad_cases" / name
    assert path.exists(), path
    with pytest.raises(granmps.CaseError) as e:
        granmps.check(path)
    assert str(e.value) == command_error(path)
    assert str(path) in str(e.value)  # the message names the file


def test_a_missing_file_is_a_case_error():
    with pytest.raises(granmps.CaseError, match="no_such_case.toml"):
        granmps.check(SOURCE / "no_such_case.toml")


def test_a_value_without_a_case_file_form_names_its_key():
    case = tomllib.loads(CASE.read_text())
    case["column"]["length"] = object()
    with pytest.raises(granmps.CaseError, match="column.length"):
        granmps.check(case)


def test_numpy_scalars_and_lists_are_values():
    import numpy as np
    c = granmps.check(CASE, set={"numerics.spacing": np.float64(0.004),
                                 "column.sections": np.array([0.5, 1.0]).tolist()})
    assert c.value("numerics.spacing") == 0.004
    assert c.value("column.sections") == [0.5, 1.0]
