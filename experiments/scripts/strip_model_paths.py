"""Make the absolute TensorBoard folder SB3 writes into a model zip's ``data`` relative
(``.../runs/paper/x/seed1/tb`` -> ``runs/paper/x/seed1/tb``), so committed models hold no
machine's paths; every other entry is copied byte for byte (the weights are unchanged).

    python experiments/scripts/strip_model_paths.py MODEL.zip [MODEL.zip ...]
"""

import re
import sys
import zipfile
from pathlib import Path

ABSOLUTE = re.compile(r'("tensorboard_log": ")(/[^"]*?/)?(runs/[^"]*|[^"/]*)(")')


def strip(path: Path) -> bool:
    with zipfile.ZipFile(path) as z:
        entries = [(info, z.read(info)) for info in z.infolist()]
    changed = False
    out = []
    for info, data in entries:
        if info.filename == "data":
            text = data.decode()
            new = ABSOLUTE.sub(lambda m: m.group(1) + m.group(3) + m.group(4), text)
            changed, data = new != text, new.encode()
        out.append((info, data))
    if changed:
        tmp = path.with_suffix(".zip.tmp")
        with zipfile.ZipFile(tmp, "w") as z:
            for info, data in out:
                z.writestr(info, data, compress_type=info.compress_type)
        tmp.replace(path)
    return changed


if __name__ == "__main__":
    for arg in sys.argv[1:]:
        if strip(Path(arg)):
            print(f"stripped {arg}")
