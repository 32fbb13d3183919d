"""Tiled copies of a LAMMPS data file in x and y, as LAMMPS's `replicate nx ny 1` makes them
(in.chute.scaled): ids offset by one copy's count per tile, positions shifted by whole boxes.
Used by perf/cpu_vs_lammps and perf/gpu/run.py."""
import gzip


def tile_xy(src, dst, nx, ny=None):
    """Writes dst with nx x ny copies of src's box (ny defaults to nx); returns the atom count."""
    ny = nx if ny is None else ny
    with gzip.open(src, "rt") if src.endswith(".gz") else open(src) as f:
        lines = f.read().split("\n")
    n = int(next(l.split()[0] for l in lines if l.strip().endswith(" atoms")))
    lo = {}
    for axis in ("x", "y"):
        a, b = next(map(float, l.split()[:2]) for l in lines if l.strip().endswith("%slo %shi" % (axis, axis)))
        lo[axis] = (a, b - a)
    copies = {"x": nx, "y": ny}
    out, section = [], None
    for line in lines:
        s = line.split()
        if line.strip().endswith(" atoms"):
            out.append("%d atoms" % (n * nx * ny))
            continue
        bounds = next((axis for axis in ("x", "y") if line.strip().endswith("%slo %shi" % (axis, axis))), None)
        if bounds:
            a, length = lo[bounds]
            out.append("%.16g %.16g %slo %shi" % (a, a + copies[bounds] * length, bounds, bounds))
            continue
        if s and s[0] in ("Atoms", "Velocities"):
            section = s[0]
            out.append(line)
            continue
        if section and len(s) >= 4 and s[0].isdigit():
            for kx in range(nx):
                for ky in range(ny):
                    t = list(s)
                    t[0] = str(int(s[0]) + (kx * ny + ky) * n)
                    if section == "Atoms":  # id type diameter density x y z ...
                        t[4] = "%.16g" % (float(s[4]) + kx * lo["x"][1])
                        t[5] = "%.16g" % (float(s[5]) + ky * lo["y"][1])
                    out.append(" ".join(t))
            continue
        out.append(line)
    with open(dst, "w") as f:
        f.write("\n".join(out))
    return n * nx * ny
