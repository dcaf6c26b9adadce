"""The report folder of a job: figures, ``summary.md`` and ``summary.json``."""

import json

import numpy as np

from pdm2learn.reconstruction import register_contour

__all__ = ["plot_confusion", "plot_contour", "plot_ranging_deviation", "write_report"]

_STYLE = {"oa": {"marker": "s", "color": "tab:red", "mfc": "none"},
          "us": {"marker": "x", "color": "tab:blue"}}  # fmt: skip


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_ranging_deviation(shots, deviation):
    """Deviation (mm) of each modality's distance from the commanded one."""
    fig, ax = _pyplot().subplots(figsize=(5.5, 3.5), layout="constrained")
    for j, m in enumerate(("oa", "us")):
        ax.plot(shots["distance"], deviation[:, j], ls="none", ms=4,
                label=m.upper(), **_STYLE[m])  # fmt: skip
    ax.axhline(0, color="k", lw=0.6)
    ax.set(xlabel="commanded distance (mm)", ylabel="deviation (mm)",
           title="Ranging on held-out shots")  # fmt: skip
    ax.legend()
    return fig


def plot_contour(result, title="Contour"):
    """The contours of :func:`reconstruct`, over the true one when known."""
    fig, ax = _pyplot().subplots(figsize=(4.5, 4.5), layout="constrained")
    if result.contour is not None:
        xy = result.points[["x", "y"]].to_numpy(float)
        truth = register_contour(xy, result.contour)
        closed = np.vstack([truth, truth[:1]])
        ax.plot(closed[:, 0], closed[:, 1], color="k", lw=0.8, label="truth")
    for (m, _), xyz in result.contours.items():
        ax.plot(xyz[:, 0], xyz[:, 1], ms=3, lw=0.5, label=m.upper(), **_STYLE[m])
    ax.set(xlabel="x (mm)", ylabel="y (mm)", aspect="equal", title=title)
    ax.legend(fontsize=8)
    return fig


def plot_confusion(result):
    """The cross-validated confusion matrix of :func:`train_classifier`."""
    fig, ax = _pyplot().subplots(figsize=(5, 4.5), layout="constrained")
    image = ax.imshow(result.confusion, vmin=0, vmax=1, cmap="Blues")
    ticks = range(len(result.labels))
    ax.set_xticks(ticks, result.labels, rotation=45, ha="right", fontsize=8)
    ax.set_yticks(ticks, result.labels, fontsize=8)
    ax.set(xlabel="predicted", ylabel="true",
           title=f"Materials, cross-validated ({result.accuracy:.2f})")  # fmt: skip
    fig.colorbar(image, ax=ax, shrink=0.8)
    return fig


def _markdown(summary):
    paper = summary["paper"]
    r, c, rec, mat = (summary[k] for k in ("ranging", "calibration",
                                           "reconstruction", "materials"))  # fmt: skip
    lines = [
        "# PDM² rig job", "",
        "| experiment | figure | this run | paper |", "|---|---|---|---|",
    ]
    for m in ("oa", "us"):
        lines.append(
            f"| ranging, {m.upper()} | max deviation 6–18 mm (mm) | "
            f"{r[m]['max_dev_mm']:.3f} | {paper['ranging_max_dev_mm'][m]:.2f} |"
        )
    lines += [
        f"| calibration | v error (°) | {c['v_error_deg']:.3f} | – |",
        f"| calibration | n error (°) | {c['n_error_deg']:.3f} | – |",
        f"| calibration | centre error across the beam (mm) | "
        f"{c['center_error_across_beam_mm']:.3f} | – |",
        f"| calibration | centre offset along the beam (mm) ¹ | "
        f"{c['center_error_along_beam_mm']:+.3f} | – |",
    ]
    for m in ("oa", "us"):
        if m in rec:
            p = paper["contour_error_mm"][m]
            lines.append(
                f"| contour ({rec['object']}), {m.upper()} | error mean ± std (mm) | "
                f"{rec[m]['mean_mm']:.3f} ± {rec[m]['std_mm']:.3f} | "
                f"{p[0]:.2f} ± {p[1]:.2f} |"
            )
    lines += [
        f"| materials | cross-validated accuracy | {mat['accuracy']:.2f} | "
        f"≥ {paper['material_accuracy']:.2f} |",
        f"| materials | the object reads as | {mat['object_material']} "
        f"({mat['object_material_share']:.0%} of its shots) | – |",
        "", "Calibration (this run, ± 1σ of the joint fit):", "",
    ]
    std = np.reshape(c["std"], (3, 3))
    rows = (("v", "v"), ("n", "n"), ("X_R (mm)", "center_mm"))
    for k, (name, key) in enumerate(rows):
        pairs = zip(c[key], std[k], strict=True)
        cells = "; ".join(f"{x:.4f} ± {s:.4f}" for x, s in pairs)
        lines.append(f"- {name}: [{cells}] (paper: {paper['calibration'][key]})")
    lines += [
        "",
        "¹ The ranging is fitted on commanded distances, stage travel from where "
        "the target's face was taken to be; an offset of that zero moves the "
        "centre along the beam by as much and cancels in every reconstruction.",
        "", "Figures: ranging.png, contours.png, materials.png.", "",
    ]
    return "\n".join(lines)


def write_report(folder, summary, test, deviation, contour, classified):
    """Write the figures, ``summary.md`` and ``summary.json`` into ``folder``."""
    figures = {
        "ranging.png": plot_ranging_deviation(test.shots, deviation),
        "contours.png": plot_contour(contour),
        "materials.png": plot_confusion(classified),
    }
    for name, fig in figures.items():
        fig.savefig(folder / name, dpi=120)
        _pyplot().close(fig)
    (folder / "summary.md").write_text(_markdown(summary))
    (folder / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
