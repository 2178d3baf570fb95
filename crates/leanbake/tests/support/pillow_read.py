# Read image files with Pillow (an independent reader) and print what it made of each as JSON:
#   python3 pillow_read.py FILE... prints [{"mode": M, "size": [W, H], "data": HEX} or
#   {"error": MESSAGE}, ...], one entry per file, level 0 only (what Pillow reads).
import json
import sys

from PIL import Image

out = []
for path in sys.argv[1:]:
    try:
        with Image.open(path) as im:
            im.load()
            out.append({"mode": im.mode, "size": list(im.size), "data": im.tobytes().hex()})
    except Exception as e:  # Pillow's refusals come as many exception types
        out.append({"error": f"{type(e).__name__}: {e}"})
json.dump(out, sys.stdout)
