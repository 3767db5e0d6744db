"""A minimal PEP 517 build backend for minmax_mpc_plant.

It builds the pure-Python wheel with the standard library alone, so that
`pip install ./python` downloads nothing (no setuptools, no wheel): CI
machines and robot computers are often offline. Metadata comes from
pyproject.toml's [project] table (name, version, description,
requires-python, dependencies).
"""

import base64
import hashlib
import io
import os
import re
import tarfile
import zipfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE = "minmax_mpc_plant"


def _project():
    text = open(os.path.join(ROOT, "pyproject.toml"), encoding="utf-8").read()
    table = text.split("[project]", 1)[1].split("\n[", 1)[0]
    fields = dict(re.findall(r'^([a-z-]+) = "(.*)"$', table, re.M))
    deps = re.search(r"^dependencies = \[(.*)\]$", table, re.M)
    fields["dependencies"] = re.findall(r'"([^"]+)"', deps.group(1)) if deps else []
    return fields


def _metadata(project):
    lines = [
        "Metadata-Version: 2.1",
        f"Name: {project['name']}",
        f"Version: {project['version']}",
        f"Summary: {project.get('description', '')}",
        f"Requires-Python: {project.get('requires-python', '>=3')}",
    ]
    lines += [f"Requires-Dist: {d}" for d in project["dependencies"]]
    return "\n".join(lines) + "\n"


def _package_files():
    base = os.path.join(ROOT, PACKAGE)
    for name in sorted(os.listdir(base)):
        if name.endswith(".py"):
            yield f"{PACKAGE}/{name}", os.path.join(base, name)


def _record_line(path, data):
    digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
    return f"{path},sha256={digest},{len(data)}"


def get_requires_for_build_wheel(config_settings=None):
    return []


def get_requires_for_build_sdist(config_settings=None):
    return []


def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
    project = _project()
    dist = f"{project['name']}-{project['version']}"
    wheel_name = f"{dist}-py3-none-any.whl"
    entries = [(arc, open(path, "rb").read()) for arc, path in _package_files()]
    entries.append((f"{dist}.dist-info/METADATA", _metadata(project).encode()))
    wheel = "Wheel-Version: 1.0\nGenerator: minmax_mpc_plant backend\nRoot-Is-Purelib: true\nTag: py3-none-any\n"
    entries.append((f"{dist}.dist-info/WHEEL", wheel.encode()))
    record = [_record_line(arc, data) for arc, data in entries] + [f"{dist}.dist-info/RECORD,,"]
    entries.append((f"{dist}.dist-info/RECORD", ("\n".join(record) + "\n").encode()))
    with zipfile.ZipFile(os.path.join(wheel_directory, wheel_name), "w", zipfile.ZIP_DEFLATED) as archive:
        for arc, data in entries:
            archive.writestr(arc, data)
    return wheel_name


def build_sdist(sdist_directory, config_settings=None):
    project = _project()
    dist = f"{project['name']}-{project['version']}"
    name = f"{dist}.tar.gz"
    with tarfile.open(os.path.join(sdist_directory, name), "w:gz") as archive:
        for rel in ["pyproject.toml", "README.md", "_backend/backend.py"]:
            archive.add(os.path.join(ROOT, rel), f"{dist}/{rel}")
        for arc, path in _package_files():
            archive.add(path, f"{dist}/{arc}")
        info = tarfile.TarInfo(f"{dist}/PKG-INFO")
        data = _metadata(project).encode()
        info.size = len(data)
        archive.addfile(info, io.BytesIO(data))
    return name
