"""Compare the outputs of run.sh for two versions: text (timings masked), every npz array byte for byte
(statistics without its timing fields), other files, and the figures pixel for pixel."""
import re, sys, json
from pathlib import Path
import numpy as np
old, new = Path(sys.argv[1]), Path(sys.argv[2])
MASK = [(re.compile(r"\d+(\.\d+)? ?(s|ms)\b"), "T s"), (re.compile(str(old)), "DIR"), (re.compile(str(new)), "DIR"),
        (re.compile(r"\(\d+\.\d s\)"), "(T s)"), (re.compile(r"it/s|\d+\.\d+it"), "")]
def clean(text):
    for rx, rep in MASK:
        text = rx.sub(rep, text)
    return text
bad = 0
for f in sorted(old.glob("*.out")) + sorted(old.glob("*.err")):
    a, b = clean(f.read_text()), clean((new / f.name).read_text()) if (new / f.name).exists() else None
    if a != b:
        bad += 1
        print(f"--- {f.name} differs")
        import difflib
        for line in list(difflib.unified_diff(a.splitlines(), (b or "").splitlines(), lineterm=""))[:14]:
            print("   ", line[:220])
for f in sorted(old.rglob("*.npz")):
    if "cache" in f.parts: continue
    g = new / f.relative_to(old)
    A, B = np.load(f, allow_pickle=False), np.load(g, allow_pickle=False)
    for k in A.files:
        if k in ("wall_time",): continue
        if k not in B.files:
            print(f"{f.name}: key {k} missing in new"); bad += 1; continue
        a, b = A[k], B[k]
        if k == "statistics":
            sa, sb = json.loads(str(a)), json.loads(str(b))
            for t in ("setup_time", "accounting_time"):
                sa.pop(t, None); sb.pop(t, None)
            if sa != sb:
                print(f"{f.name}: statistics differ: {set(k2 for k2 in sa if sa.get(k2) != sb.get(k2))}"); bad += 1
            continue
        if a.dtype != b.dtype or a.shape != b.shape or a.tobytes() != b.tobytes():
            print(f"{f.name}: {k} differs"); bad += 1
    extra = set(B.files) - set(A.files)
    if extra: print(f"{f.name}: new keys {sorted(extra)}")
for f in sorted(old.rglob("*")):
    if f.is_dir() or "cache" in f.parts or f.suffix in (".npz", ".out", ".err", ".png", ".gif"): continue
    g = new / f.relative_to(old)
    if not g.exists(): print(f"missing in new: {f.relative_to(old)}"); bad += 1
    elif clean(f.read_text(errors="replace")) != clean(g.read_text(errors="replace")):
        print(f"file differs: {f.relative_to(old)}"); bad += 1
for f in sorted(old.rglob("*.png")):
    if "cache" in f.parts: continue
    g = new / f.relative_to(old)
    if not g.exists(): print(f"missing png {f.relative_to(old)}"); bad += 1; continue
    from PIL import Image
    if np.asarray(Image.open(f)).tobytes() != np.asarray(Image.open(g)).tobytes():
        print(f"png differs: {f.relative_to(old)}"); bad += 1
print("differences:", bad)
