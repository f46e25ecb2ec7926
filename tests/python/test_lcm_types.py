"""The generated LCM types: every lcmtypes/*.lcm is importable from Python and in the lcm-spy jar."""

import re
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TYPES = sorted(re.search(r"struct\s+(\w+)", p.read_text()).group(1)
               for p in (ROOT / "lcmtypes").glob("*.lcm"))


def test_every_type_has_a_utime_first():
    for path in (ROOT / "lcmtypes").glob("*.lcm"):
        fields = re.findall(r"^\s*([\w\[\]]+)\s+(\w+)", path.read_text().split("{", 1)[1], re.MULTILINE)
        assert fields[0] == ("int64_t", "utime"), f"{path.name}: first field must be int64_t utime"


def byte_fields(name: str) -> list[str]:
    text = next(p.read_text() for p in (ROOT / "lcmtypes").glob("*.lcm")
                if re.search(rf"struct\s+{name}\b", p.read_text()))
    return re.findall(r"^\s*byte\s+(\w+)", text, re.MULTILINE)


@pytest.mark.parametrize("name", TYPES)
def test_python_type_round_trips(name):
    module = __import__("robdvt_lcm", fromlist=[name])
    message_type = getattr(module, name)
    message = message_type()
    message.utime = 1234567
    for field in byte_fields(name):  # lcm-gen's Python default for byte arrays is a str
        setattr(message, field, b"")
    assert message_type.decode(message.encode()).utime == 1234567


def test_java_jar_for_lcm_spy_holds_every_type():
    jar = ROOT / "build" / "robdvt_lcm.jar"
    assert jar.is_file(), f"{jar}: not built (the build makes it when a JDK is present)"
    classes = set(zipfile.ZipFile(jar).namelist())
    missing = [t for t in TYPES if f"robdvt_lcm/{t}.class" not in classes]
    assert not missing, f"{jar}: missing {missing}"
