"""`hairbot bench bus`: RGB-D frames from one process to another through the router, as deployed.

A publisher process sends 640x480 RGB + 16-bit depth RgbdFrames at 30 Hz (raw, then compressed);
this process receives and decodes them. Latency is receive-and-decode time minus the frame's
`stamp_ns`; lost frames come from `seq` gaps; CPU is each process's user+system time over the run.
The ceiling run publishes as fast as it can. A memcpy of the same payload is the physical limit.
"""

from __future__ import annotations

import resource
import subprocess
import sys
import time

import numpy as np

from common.bus import BusSettings, open_bus
from common.geometry import KINECT_V1_K
from common.messages import RgbdFrame

W, H = 640, 480
WARMUP_S = 1.0


def synthetic_frame(i: int) -> RgbdFrame:
    """A frame with image content that compresses like a real one (gradients + noise), not zeros."""
    rng = np.random.default_rng(i)
    yy, xx = np.mgrid[0:H, 0:W]
    rgb = np.stack([(xx + i) % 256, (yy * 2) % 256, (xx + yy) % 256], axis=-1).astype(np.uint8)
    rgb = np.clip(rgb + rng.integers(0, 8, rgb.shape), 0, 255).astype(np.uint8)
    depth = (800 + 100 * np.sin(xx / 40.0) + rng.integers(0, 4, (H, W))).astype(np.uint16)
    return RgbdFrame(source="test", K=KINECT_V1_K.copy(),
                     T_base_cam=np.eye(4), depth_scale=0.001, rgb=rgb, depth=depth)


def publish(connect: str, hz: float, seconds: float, compress: bool, shm_pool_mb: int, certs_dir: str = "") -> None:
    """The publisher process: `python -m benchmarks.bus ENDPOINT HZ SECONDS COMPRESS SHM_MB [CERTS_DIR]` (hz 0 =
    flat out; with CERTS_DIR, over TLS as the camera)."""
    settings = BusSettings(connect=[connect], compress_images=compress, shm_pool_mb=shm_pool_mb, certs_dir=certs_dir,
                           identity="camera_kinect" if certs_dir else "")
    frames = [synthetic_frame(i) for i in range(4)]
    with open_bus(settings, "bench-publisher", alive=False) as bus:
        pub = bus.publisher("camera/rgbd")
        deadline = time.monotonic() + 30
        while not pub.has_subscribers() and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.3)
        start = time.monotonic()
        i = 0
        while time.monotonic() - start < seconds:
            frame = frames[i % len(frames)]
            frame.stamp_ns = time.time_ns()
            pub.put(frame)
            i += 1
            if hz > 0:
                time.sleep(max(0.0, start + i / hz - time.monotonic()))
        time.sleep(0.5)  # let the last frames arrive before the session closes


def _cpu_s(usage: resource.struct_rusage) -> float:
    return usage.ru_utime + usage.ru_stime


def run_case(connect: str, hz: float, seconds: float, compress: bool, shm_pool_mb: int = 64, certs_dir: str = "") -> dict:
    settings = BusSettings(connect=[connect], shm_pool_mb=shm_pool_mb, certs_dir=certs_dir, identity="app" if certs_dir else "")
    latencies, seqs = [], []
    with open_bus(settings, "bench-subscriber", alive=False) as bus:
        inbox = bus.inbox("camera/rgbd")
        me0 = _cpu_s(resource.getrusage(resource.RUSAGE_SELF))
        kids0 = _cpu_s(resource.getrusage(resource.RUSAGE_CHILDREN))
        proc = subprocess.Popen([sys.executable, "-m", "benchmarks.bus", connect, str(hz), str(seconds), str(int(compress)), str(shm_pool_mb),
                                 certs_dir])
        t0, first = time.monotonic(), None
        while True:
            got = inbox.get(timeout=0.5)
            if got is not None:
                first = first or time.monotonic()
                if time.monotonic() - first >= WARMUP_S:  # the first frames wait for connections and SHM pools
                    latencies.append((time.time_ns() - got.message.stamp_ns) / 1e6)
                    seqs.append(got.message.seq)
            elif proc.poll() is not None:
                break
        wall = time.monotonic() - t0
        me1 = _cpu_s(resource.getrusage(resource.RUSAGE_SELF))
        proc.wait()
        publisher_cpu = _cpu_s(resource.getrusage(resource.RUSAGE_CHILDREN)) - kids0
    sent = (max(seqs) - min(seqs) + 1) if seqs else 0
    lat = np.array(latencies) if latencies else np.array([np.nan])
    return {
        "mode": ("compressed" if compress else "raw") + ("" if shm_pool_mb else ", no SHM") + (", TLS" if certs_dir else ""),
        "target_hz": hz or "max",
        "received": len(seqs), "sent": sent, "lost": sent - len(seqs),
        "rate_hz": len(seqs) / max(1e-9, seconds - WARMUP_S),
        "latency_p50_ms": float(np.percentile(lat, 50)), "latency_p95_ms": float(np.percentile(lat, 95)),
        "bytes_per_frame": len(synthetic_frame(0).encode(compress=compress)),  # what the publisher puts
        "cpu_publisher_pct": 100 * publisher_cpu / wall, "cpu_subscriber_pct": 100 * (me1 - me0) / wall,
    }


def memcpy_baseline(nbytes: int, repeats: int = 200) -> dict:
    src = np.random.default_rng(0).integers(0, 255, nbytes, dtype=np.uint8)
    dst = np.empty_like(src)
    t = time.perf_counter()
    for _ in range(repeats):
        np.copyto(dst, src)
    per = (time.perf_counter() - t) / repeats
    return {"bytes": nbytes, "memcpy_ms": per * 1e3, "memcpy_frames_per_s": 1 / per}


if __name__ == "__main__":
    publish(sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), bool(int(sys.argv[4])), int(sys.argv[5]), *sys.argv[6:7])
