# Run with a Python that has opencv-python-headless and numpy: python3 opencv_golden.py
# Records OpenCV's answer on small frame pairs for perception/tests/opencv_golden.rs.
# The frames are rebuilt identically in Rust from this description.
import cv2, numpy as np
rng = np.random.default_rng(6)
def base(w, h):
    y, x = np.mgrid[0:h, 0:w]
    return np.stack([(x * 7 + y * 13) % 256, (x * 3 + y * 5) % 256, (x * 11 + y) % 256], -1).astype(np.int64)
out = []
for case in range(120):
    w, h = int(rng.integers(20, 160)), int(rng.integers(20, 160))
    before = base(w, h)
    after = before.copy()
    rects = []
    for _ in range(int(rng.integers(1, 9))):
        rw, rh = int(rng.integers(1, 40)), int(rng.integers(1, 40))
        x, y = int(rng.integers(0, w)), int(rng.integers(0, h))
        # deltas around the threshold: gray 5 vs 6 boundary, and big ones
        d = [int(v) for v in rng.choice([-30, -9, -8, -7, 0, 7, 8, 9, 12, 40], size=3)]
        rects.append((x, y, rw, rh, *d))
        after[y:y + rh, x:x + rw] = np.clip(before[y:y + rh, x:x + rw] + np.array(d), 0, 255)
    # RGB order in our frames; OpenCV wants BGR
    bgr = lambda a: np.ascontiguousarray(a[..., ::-1].astype(np.uint8))
    diff = cv2.absdiff(bgr(before), bgr(after))
    gray = cv2.cvtColor(diff, cv2.COLOR_BGR2GRAY)
    _, thresh = cv2.threshold(gray, 5, 255, cv2.THRESH_BINARY)
    dil = cv2.dilate(thresh, np.ones((20, 20), np.uint8), iterations=1)
    cs, _ = cv2.findContours(dil, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    out.append(f"case {w} {h} {int((thresh > 0).sum())}")
    out += ["rect " + " ".join(map(str, r)) for r in rects]
    for c in sorted(cs, key=lambda c: cv2.boundingRect(c)):
        x, y, bw, bh = cv2.boundingRect(c)
        out.append(f"contour {x} {y} {bw} {bh} {int(round(2 * cv2.contourArea(c)))}")
open("__import__("os").path.join(__import__("os").path.dirname(__file__), "opencv_golden.txt")", "w").write(
    "# OpenCV " + cv2.__version__ + ": absdiff, BGR2GRAY, threshold 5, dilate 20x20, RETR_EXTERNAL contours\n"
    "# case W H changed_pixels / rect x y w h dR dG dB (after = clamp(before + d)) / contour x y w h 2*area\n"
    + "\n".join(out) + "\n")
