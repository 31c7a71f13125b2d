"""The ParaView export (`sandquake export OUT.h5 --vtk DIR`): read back with meshio, the VTU
files hold each snapshot's particles, contacts and pores exactly as the HDF5 file does."""

import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import sandquake
from sandquake import results

meshio = pytest.importorskip("meshio")


def test_vtk_export_matches_the_hdf5_snapshots(paper, tmp_path):
    out = tmp_path / "case1.h5"
    sandquake.run_case(str(paper / "case1.toml"), str(out), until=0.02)
    vtk = tmp_path / "vtk"
    done = subprocess.run([sys.executable, "-m", "sandquake", "export", str(out), "--vtk", str(vtk)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    with results.open_result(str(out)) as r:
        snaps = r.snapshots
        # the PVD collections list every snapshot with its time
        for what in ["particles", "contacts", "pores"]:
            entries = ET.parse(vtk / f"{what}.pvd").getroot().findall("./Collection/DataSet")
            assert [float(e.get("timestep")) for e in entries] == [s.time for s in snaps], what
        for k, s in enumerate(snaps):
            name = f"{k:06d}"
            p = meshio.read(vtk / f"particles_{name}.vtu")
            np.testing.assert_array_equal(p.points[:, :2], s.position)
            np.testing.assert_array_equal(p.point_data["radius"], s.radius)
            np.testing.assert_array_equal(p.point_data["velocity"][:, :2], s.velocity)
            np.testing.assert_array_equal(p.point_data["role"], s.role)
            np.testing.assert_array_equal(p.point_data["id"], np.arange(len(s.radius)))
            c = meshio.read(vtk / f"contacts_{name}.vtu")
            lines = c.cells_dict["line"]
            np.testing.assert_array_equal(lines[:, 0], s.contact_i)
            np.testing.assert_array_equal(lines[:, 1], s.contact_j)
            np.testing.assert_array_equal(c.cell_data["normal_force"][0], s.normal_force)
            np.testing.assert_array_equal(c.cell_data["tangential_force"][0], s.tangential_force)
            d = s.position[s.contact_j] - s.position[s.contact_i]
            np.testing.assert_allclose(c.cell_data["normal"][0][:, :2], d / np.linalg.norm(d, axis=1)[:, None], rtol=1e-15, atol=1e-15)
            q = meshio.read(vtk / f"pores_{name}.vtu")
            pressure = np.concatenate(q.cell_data["pressure"])
            np.testing.assert_array_equal(pressure, s.pores["pressure"])
            np.testing.assert_array_equal(np.concatenate(q.cell_data["area"]), s.pores["area"])
            # each polygon runs through its pore's corner particles
            v, o = s.pores["polygon_vertices"], s.pores["polygon_offsets"]
            polygons = [c for block in q.cells for c in block.data]
            assert len(polygons) == len(o) - 1
            assert all(list(poly) == list(v[o[m]:o[m + 1]]) for m, poly in enumerate(polygons))
