# Decode BC4/BC5/BC7 levels with texture2ddecoder (an independent decoder) and print the
# decoded channels as JSON:
#   python3 bc_decode.py < [{"format": "bc4"|"bc5"|"bc7", "width": W, "height": H, "data": HEX}, ...]
# prints [[R, ...], [R, G, ...] or [R, G, B, A, ...], ...]: 8-bit codes, row-major, one list
# per level. texture2ddecoder writes BGRA: BC4's value lands in R, BC5's two in R and G.
import json
import sys

import texture2ddecoder

out = []
for level in json.load(sys.stdin):
    w, h = level["width"], level["height"]
    data = bytes.fromhex(level["data"])
    if level["format"] == "bc4":
        bgra = texture2ddecoder.decode_bc4(data, w, h)
        out.append([bgra[4 * i + 2] for i in range(w * h)])
    elif level["format"] == "bc5":
        bgra = texture2ddecoder.decode_bc5(data, w, h)
        out.append([bgra[4 * i + c] for i in range(w * h) for c in (2, 1)])
    else:
        bgra = texture2ddecoder.decode_bc7(data, w, h)
        out.append([bgra[4 * i + c] for i in range(w * h) for c in (2, 1, 0, 3)])
json.dump(out, sys.stdout)
