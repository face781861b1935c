"""Extracts the distortion profiles of rectilinear lenses from the lensfun database into
`training/lensfun.tsv`, the table `brown_conrady::synth::real_lenses` converts to
Brown-Conrady coefficients and the `generate` example samples training cameras from.

    apt-get download liblensfun-data-v1 && dpkg-deb -x liblensfun-data-v1_*.deb lensfun
    python3 training/lensfun_profiles.py lensfun/usr/share/lensfun/version_1

One row per (lens, focal length) calibration: the lens (maker and model), the crop factor
and aspect ratio of the camera it was calibrated on (lensfun's default aspect is 3:2), the
focal length in mm, the model (`poly3`, `poly5` or `ptlens`) and its coefficients in
lensfun's convention (radius 1 at half the shorter side of the calibration frame). Fisheye,
equisolid, stereographic and panoramic lenses are left out: the Brown-Conrady model is for
rectilinear lenses. The lens data are CC BY-SA 3.0 (the lensfun project), and so is the
table.
"""

import glob
import os
import sys
import xml.etree.ElementTree as ET

OUT = os.path.join(os.path.dirname(__file__), "lensfun.tsv")
TERMS = {"poly3": ["k1"], "poly5": ["k1", "k2"], "ptlens": ["a", "b", "c"]}


def aspect(text):
    """`3:2` (or a plain number) as long side over short side."""
    if ":" in text:
        a, b = (float(v) for v in text.split(":"))
    else:
        a, b = float(text), 1.0
    return max(a, b) / min(a, b)


def rows(directory):
    for path in sorted(glob.glob(os.path.join(directory, "*.xml"))):
        for lens in ET.parse(path).getroot().findall("lens"):
            if (lens.findtext("type") or "rectilinear").strip() != "rectilinear":
                continue
            names = [m.text for m in lens.findall("model") if "lang" not in m.attrib]
            calibration = lens.find("calibration")
            crop = lens.findtext("cropfactor")
            if not names or calibration is None or crop is None:
                continue
            maker = lens.findtext("maker") or ""
            name = names[0] if names[0].startswith(maker) else f"{maker} {names[0]}"
            name = " ".join(name.split())
            ratio = aspect(lens.findtext("aspect-ratio") or "3:2")
            for d in calibration.findall("distortion"):
                model = d.attrib.get("model")
                if model not in TERMS:
                    continue
                terms = [float(d.attrib.get(t, "0")) for t in TERMS[model]]
                terms += [0.0] * (3 - len(terms))
                yield [name.replace("\t", " "), float(crop), ratio, float(d.attrib["focal"]),
                       model] + terms


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    table = list(rows(sys.argv[1]))
    with open(OUT, "w") as f:
        f.write("# lensfun database 0.3.3 (Debian liblensfun-data-v1), CC BY-SA 3.0; "
                "written by training/lensfun_profiles.py\n")
        f.write("lens\tcrop\taspect\tfocal_mm\tmodel\tc1\tc2\tc3\n")
        for r in table:
            f.write("\t".join([r[0], f"{r[1]:g}", f"{r[2]:.6g}", f"{r[3]:g}", r[4]]
                              + [f"{v:.9g}" for v in r[5:]]) + "\n")
    print(f"wrote {len(table)} profiles of {len({r[0] for r in table})} lenses to {OUT}")


if __name__ == "__main__":
    main()
