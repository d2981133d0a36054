#!/usr/bin/env bash
# A run's files as other tools read them (seconds). Every NetCDF file (the DEM's and the
# continuum's fields.nc, their spectrum.nc): xarray opens it with its default decoding; every
# variable's units string is one UDUNITS (udunits2) and pint parse, and a number of a scale
# ("1") carries that scale in granwave_units. The particle snapshots: VTK's own XML reader
# (python3-vtk9) reads each .vtp with one vertex per disk and its arrays, and snapshots.pvd
# lists them at their times. Where ParaView is installed (pvpython; not by install-deps: 540 MB),
# its CF reader steps through fields.nc's windows and reads E as netCDF4 does, and it opens
# the snapshots' collection.
set -u
gw=$1
src=$2
source "$src/tests/check_lib.sh"
py=/usr/bin/python3
"$gw" run "$src/tests/data/tiny_run.toml" --out "$tmp/run" --no-report --threads 2 > /dev/null 2>&1
check "the tiny run" test -s "$tmp/run/dem/fields.nc"
mapfile -t files < <(find "$tmp/run" -name "*.nc" | sort)
check "four NetCDF files (DEM and continuum fields, their spectra)" test ${#files[@]} -eq 4
"$py" - "${files[@]}" > "$tmp/units.txt" 2> "$tmp/py.err" <<'PY'
import sys
import pint
import xarray as xr
ureg = pint.UnitRegistry()
bad = []
for f in sys.argv[1:]:
    ds = xr.open_dataset(f)  # default decoding: times, CF attributes
    for name, v in list(ds.variables.items()):
        u = v.attrs.get("units")
        if u is None:
            if name != "time_bnds":
                bad.append(f"{f}:{name}: no units")
            continue
        try:
            ureg.Unit(u)
        except Exception as e:
            bad.append(f"{f}:{name}: pint cannot parse {u!r} ({e})")
        # Every granwave quantity is a number of a model scale: units "1" ("m g d" would read
        # as metre gram day), the scale in granwave_units.
        if u != "1":
            bad.append(f"{f}:{name}: units {u!r}: a model scale belongs in granwave_units")
        elif not v.attrs.get("granwave_units"):
            bad.append(f"{f}:{name}: units = 1 without granwave_units")
        print(u)
    ds.close()
for b in bad:
    print(b, file=sys.stderr)
sys.exit(1 if bad else 0)
PY
check "xarray opens every file; pint parses every units string; each scale named" test $? -eq 0
cat "$tmp/py.err"
check "UDUNITS parses every units string" bash -c "sort -u '$tmp/units.txt' | while read -r u; do
  udunits2 -H \"\$u\" -W '' 2>&1 | grep -q \"Don't recognize\" && { echo \"udunits2: \$u\"; exit 1; }; done; exit 0"
check "the fields' scales: E in m g d, its power in (m g d)^2" "$py" -c "
import netCDF4, sys
a = netCDF4.Dataset('$tmp/run/dem/fields.nc'); s = netCDF4.Dataset('$tmp/run/analysis/spectrum.nc')
ok = a['E'].granwave_units == 'm g d' and a['szz'].granwave_units == 'm g / d' and a['z'].granwave_units == 'L' \
     and a['time'].granwave_units == '1/omega_p' and s['power_E'].granwave_units == '(m g d)^2' and s['power_E'].units == '1'
sys.exit(0 if ok else 1)"
check "VTK reads the snapshot and its collection" "$py" - "$tmp/run/dem" <<'PY'
import os, sys, xml.etree.ElementTree as ET
import vtk
d = sys.argv[1]
sets = ET.parse(os.path.join(d, "snapshots.pvd")).getroot().find("Collection").findall("DataSet")
assert len(sets) == 1, len(sets)  # the tiny case: a quarter period in, no later ones
for ds in sets:
    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(os.path.join(d, ds.get("file")))
    r.Update()
    o = r.GetOutput()
    n = o.GetNumberOfPoints()
    assert n > 700 and o.GetNumberOfVerts() == n, (n, o.GetNumberOfVerts())  # 700 disks and the walls'
    pd = o.GetPointData()
    names = {pd.GetArrayName(i) for i in range(pd.GetNumberOfArrays())}
    need = {"radius", "id", "species", "velocity", "spin", "force", "contact_force_sum", "force_over_mean",
            "elastic_energy", "kinetic_energy"}
    assert need <= names, need - names
    assert pd.GetArray("velocity").GetNumberOfComponents() == 3 and pd.GetArray("force").GetNumberOfComponents() == 3
    r0 = [pd.GetArray("radius").GetValue(i) for i in range(n)]
    assert 0.45 < min(r0) and max(r0) < 0.55, (min(r0), max(r0))
    t = o.GetFieldData().GetArray("TimeValue").GetValue(0)
    assert abs(t - float(ds.get("timestep"))) <= 1e-12 * t, (t, ds.get("timestep"))
PY
if command -v pvpython > /dev/null; then
  timeout 300 pvpython --force-offscreen-rendering - "$tmp/run/dem" > "$tmp/pv.out" 2>&1 <<'PY'
import os, sys
import netCDF4
from paraview.simple import NetCDFReader, OpenDataFile, UpdatePipeline, servermanager
d = sys.argv[1]
f = os.path.join(d, "fields.nc")
r = NetCDFReader(FileName=[f])
r.Dimensions = "(z, x)"
r.UpdatePipelineInformation()
times = list(r.TimestepValues)
with netCDF4.Dataset(f) as nc:
    t = nc["time"][:]
    e = nc["E"][5]
assert len(times) == len(t) and abs(times[5] - t[5]) < 1e-12, (len(times), len(t))
UpdatePipeline(time=times[5], proxy=r)
g = servermanager.Fetch(r)
a = g.GetPointData().GetArray("E")
vals = [a.GetValue(i) for i in range(a.GetNumberOfTuples())]
assert len(vals) == e.size and max(abs(v - w) for v, w in zip(vals, e.ravel())) < 1e-12
p = OpenDataFile(os.path.join(d, "snapshots.pvd"))
UpdatePipeline(proxy=p)
assert servermanager.Fetch(p).GetNumberOfPoints() > 700
print("paraview ok")
PY
  check "ParaView's CF reader steps through fields.nc and reads E; it opens snapshots.pvd" grep -q "paraview ok" "$tmp/pv.out"
fi
finish
