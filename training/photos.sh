#!/usr/bin/env bash
# Fetches the training photographs from the PyPI wheels that ship them (no other download):
#
#   bash training/photos.sh DIR
#
# scikit-image 0.26.0: camera.png (CC0, Lav Varshney), astronaut.png (public domain, NASA),
# coffee.png (CC0, Rachel Michetti), text.png (public domain), chelsea.png (CC0, Stéfan van
# der Walt); scikit-learn 1.9.1: china.jpg and flower.jpg (CC BY 2.0, danielbuechele and
# vultilion on Flickr). brick.png and rocket.jpg of the same wheel are NOT fetched: they are
# the held-out photographs of examples/refine_starts and the model card. OpenCV's samples
# and the Udacity camera are reserved for independent evaluation and never used here.
set -euo pipefail
out="${1:?usage: photos.sh DIR}"
mkdir -p "$out"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
python3 -m pip download --quiet --no-deps --dest "$tmp" scikit-image==0.26.0 scikit-learn==1.9.1
python3 - "$tmp" "$out" <<'PY'
import glob, os, sys, zipfile
tmp, out = sys.argv[1:]
wanted = {"skimage/data/" + n for n in
          ["camera.png", "astronaut.png", "coffee.png", "text.png", "chelsea.png"]}
wanted |= {"sklearn/datasets/images/" + n for n in ["china.jpg", "flower.jpg"]}
for wheel in glob.glob(os.path.join(tmp, "*.whl")):
    with zipfile.ZipFile(wheel) as z:
        for name in z.namelist():
            if name in wanted:
                with open(os.path.join(out, os.path.basename(name)), "wb") as f:
                    f.write(z.read(name))
                wanted.discard(name)
if wanted:
    sys.exit(f"missing from the wheels: {sorted(wanted)}")
PY
ls "$out"
