#!/usr/bin/env python3
"""Plot a bagnold run's steady-state profiles from its run.h5 with h5py and matplotlib.

    examples/python/plot_profiles.py RUN_DIR [--out PROFILES.png] [--windows K]

Averages the last K profile windows (default: all) and draws, as the paper does, height above
the base on the vertical axis: the velocity v_x(z), the packing fraction phi(z) and, when the
run sampled stress, sigma_zz(z) and -sigma_xz(z). The layout it reads is docs/output-format.md's.
Prints the file it wrote and the bulk values it read. Debian's python3-h5py and
python3-matplotlib live under /usr/bin/python3: started by another interpreter without them,
the script runs itself again under that one."""
import argparse
import os
import sys

try:
    import h5py
    import numpy as np
    import matplotlib
except ImportError:
    if sys.executable != "/usr/bin/python3" and os.path.exists("/usr/bin/python3"):
        os.execv("/usr/bin/python3", ["/usr/bin/python3"] + sys.argv)
    sys.exit("plot_profiles.py: needs h5py, numpy and matplotlib (Debian: apt-get install python3-h5py "
             "python3-matplotlib)")
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_windows(path, last):
    """The profile windows' mean fields, heights measured from the base's top."""
    with h5py.File(path, "r") as f:
        scene, profiles = f["scene"], f["profiles"]
        base_top = scene.attrs["base_top"]
        z = profiles["z"][:] - base_top
        names = sorted(k for k in profiles if k.startswith("window_"))
        if not names:
            sys.exit("plot_profiles.py: %s has no profile windows (a run with [profiles] that sampled)" % path)
        names = names[-last:] if last else names
        fields = {}
        for key in ("vx", "phi", "number"):
            fields[key] = np.mean([profiles[n][key][:] for n in names], axis=0)
        if "stress" in profiles[names[0]]:
            stress = np.mean([profiles[n]["stress"][:] for n in names], axis=0)  # (bins, 3, 3)
            fields["szz"] = stress[:, 2, 2]
            fields["sxz"] = 0.5 * (stress[:, 0, 2] + stress[:, 2, 0])  # symmetric part, as bagnold analyze
        theta = profiles[names[-1]].attrs["theta"]
        name = scene.attrs["name"]
        return (z, fields, theta, len(names), name.decode() if isinstance(name, bytes) else str(name),
                int(scene.attrs["dimension"]))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run_dir")
    ap.add_argument("--out", help="PNG to write (default RUN_DIR/profiles.png)")
    ap.add_argument("--windows", type=int, default=0, help="average the last K windows (default: all)")
    args = ap.parse_args()
    z, f, theta, n, name, dims = read_windows(os.path.join(args.run_dir, "run.h5"), args.windows)
    inside = f["number"] > 0.05 * f["number"].max()  # the bins the pile fills
    if not inside.any():
        sys.exit("plot_profiles.py: no bin holds grains in %s" % args.run_dir)
    top = z[inside].max() + 1.0 if inside.any() else z.max()
    unit = "m g / d^2" if dims == 3 else "m g / d"
    panels = [("vx", r"$v_x$ ($\sqrt{g d}$)"), ("phi", r"packing fraction $\phi$")] + (
        [("szz", r"$\sigma_{zz}$ (%s)" % unit), ("sxz", r"$-\sigma_{xz}$ (%s)" % unit)] if "szz" in f else [])
    fig, axes = plt.subplots(1, len(panels), figsize=(3.2 * len(panels), 4.2), sharey=True)
    for ax, (key, label) in zip(axes, panels):
        values = -f[key] if key == "sxz" else f[key]
        ax.plot(values[z <= top], z[z <= top], "o-", ms=3)
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("height above the base, $z$ ($d$)")
    axes[0].set_ylim(0, top)
    fig.suptitle("%s at %.4g degrees, mean of %d profile windows" % (name, theta, n))
    fig.tight_layout()
    out = args.out or os.path.join(args.run_dir, "profiles.png")
    fig.savefig(out, dpi=110)
    mid = inside & (z > 0.25 * top) & (z < 0.75 * top)
    print("wrote %s (%d windows; bulk phi %.4g, v_x from %.4g to %.4g)" % (
        out, n, np.nanmean(f["phi"][mid]) if mid.any() else float("nan"), np.nanmin(f["vx"][inside]),
        np.nanmax(f["vx"][inside])))


if __name__ == "__main__":
    main()
