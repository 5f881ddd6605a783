"""Forces MuJoCo has no element for, applied by one passive-force callback:

- water below a horizontal surface: buoyancy and drag on listed spheres (MuJoCo's own
  fluid model fills all space, so a pool with a surface needs a callback);
- the drive's force cap as a magnitude: the three slides' servo forces together never
  exceed drive.force_cap, whichever way they push (MuJoCo limits each actuator on its
  own: a box, where the arm's compliant wrist is a ball).

A Python mjcb_passive holds the GIL and serializes the rollout threads, so the callback
is a few lines of C, compiled with gcc on first use into a per-user cache and installed
through ctypes (a Python fallback where no compiler is found). It reads its parameters
from the model's numeric fields, so models without them are untouched:

    hot_water:     [level_z, density, drag_coefficient, rot_damping, nballs, (body_id, radius) * nballs]
    hot_drive_cap: [cap, kp, kv, (dof, actuator) * 3]

Forces on a sphere of radius r whose centre is h below the surface (submerged
depth s = clip(r + h, 0, 2r)):
    buoyancy  rho g V(s) upward, V(s) = pi s^2 (3r - s) / 3 (spherical cap);
    drag      -1/2 rho Cd A |v| v with A = pi r^2 scaled by the submerged fraction;
    rotation  -rot_damping * (V(s) / V) * omega.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import subprocess
import tempfile
from pathlib import Path

import mujoco
import numpy as np

NUMERIC = "hot_water"
DRIVE_CAP = "hot_drive_cap"

C_SOURCE = r"""
#include <math.h>
#include <mujoco/mujoco.h>

static void drive_cap(const mjModel* m, mjData* d) {
  /* the slides' position servos (kp (ctrl - q) - kv qdot, each clipped to its own range)
     scaled back to the cap where together they exceed it */
  int id = mj_name2id(m, mjOBJ_NUMERIC, "hot_drive_cap");
  if (id < 0 || m->numeric_size[id] < 9) return;
  const mjtNum* p = m->numeric_data + m->numeric_adr[id];
  mjtNum cap = p[0], kp = p[1], kv = p[2], f[3], norm2 = 0;
  for (int i = 0; i < 3; i++) {
    int dof = (int)p[3 + 2 * i], act = (int)p[4 + 2 * i];
    int qadr = m->jnt_qposadr[m->dof_jntid[dof]];
    mjtNum u = kp * (d->ctrl[act] - d->qpos[qadr]) - kv * d->qvel[dof];
    if (m->actuator_forcelimited[act]) {
      mjtNum lo = m->actuator_forcerange[2 * act], hi = m->actuator_forcerange[2 * act + 1];
      u = u < lo ? lo : (u > hi ? hi : u);
    }
    f[i] = u;
    norm2 += u * u;
  }
  if (norm2 <= cap * cap || norm2 <= 0) return;
  mjtNum scale = cap / sqrt(norm2) - 1.0;
  for (int i = 0; i < 3; i++) d->qfrc_passive[(int)p[3 + 2 * i]] += scale * f[i];
}

void hot_water_passive(const mjModel* m, mjData* d) {
  drive_cap(m, d);
  int id = mj_name2id(m, mjOBJ_NUMERIC, "hot_water");
  if (id < 0) return;
  const mjtNum* p = m->numeric_data + m->numeric_adr[id];
  int size = m->numeric_size[id];
  if (size < 5) return;
  mjtNum level = p[0], rho = p[1], cd = p[2], rot = p[3];
  int n = (int)p[4];
  mjtNum g = -m->opt.gravity[2];
  for (int i = 0; i < n && 5 + 2 * i + 1 < size; i++) {
    int b = (int)p[5 + 2 * i];
    mjtNum r = p[6 + 2 * i];
    if (b <= 0 || b >= m->nbody) continue;
    const mjtNum* c = d->xipos + 3 * b;
    mjtNum s = level - (c[2] - r);
    if (s <= 0) continue;
    if (s > 2 * r) s = 2 * r;
    mjtNum vol = M_PI * s * s * (3 * r - s) / 3.0;
    mjtNum frac = vol / (4.0 / 3.0 * M_PI * r * r * r);
    mjtNum vel[6];
    mj_objectVelocity(m, d, mjOBJ_BODY, b, vel, 0);
    mjtNum* w = vel;       /* angular, world orientation */
    mjtNum* v = vel + 3;   /* linear at the body's centre of mass */
    mjtNum speed = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    mjtNum k = 0.5 * rho * cd * M_PI * r * r * frac * speed;
    mjtNum force[3] = {-k * v[0], -k * v[1], rho * g * vol - k * v[2]};
    mjtNum torque[3] = {-rot * frac * w[0], -rot * frac * w[1], -rot * frac * w[2]};
    mjtNum point[3] = {c[0], c[1], c[2]};
    mj_applyFT(m, d, force, torque, point, b, d->qfrc_passive);
  }
}
"""

_installed = {"kind": None, "lib": None, "fn": None}


def _cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    p = Path(base) / "hot"
    try:
        p.mkdir(parents=True, exist_ok=True)
        return p
    except OSError:
        return Path(tempfile.gettempdir())


def _compile() -> Path:
    pkg = Path(mujoco.__file__).resolve().parent
    libs = sorted(pkg.glob("libmujoco.so*"))
    if not libs:
        raise RuntimeError("libmujoco.so not found beside the mujoco package")
    tag = hashlib.sha1((C_SOURCE + mujoco.__version__).encode()).hexdigest()[:12]
    out = _cache_dir() / f"hot_water_{tag}.so"
    if out.is_file():
        return out
    src = out.with_suffix(".c")
    src.write_text(C_SOURCE)
    tmp = out.with_suffix(f".{os.getpid()}.tmp")
    cmd = ["gcc", "-O2", "-shared", "-fPIC", "-o", str(tmp), str(src), f"-I{pkg / 'include'}",
           str(libs[0]), f"-Wl,-rpath,{pkg}", "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f"compiling the passive callback failed: {res.stderr.strip()[:400]}")
    os.replace(tmp, out)   # atomic: concurrent workers never load a half-written library
    return out


def _python_drive_cap(m, d):
    nid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, DRIVE_CAP)
    if nid < 0 or m.numeric_size[nid] < 9:
        return
    p = m.numeric_data[m.numeric_adr[nid]:m.numeric_adr[nid] + 9]
    cap, kp, kv = p[:3]
    dofs, acts = p[3::2].astype(int), p[4::2].astype(int)
    f = np.empty(3)
    for i, (dof, act) in enumerate(zip(dofs, acts)):
        u = kp * (d.ctrl[act] - d.qpos[m.jnt_qposadr[m.dof_jntid[dof]]]) - kv * d.qvel[dof]
        if m.actuator_forcelimited[act]:
            u = float(np.clip(u, *m.actuator_forcerange[act]))
        f[i] = u
    n = float(np.linalg.norm(f))
    if n > cap:
        d.qfrc_passive[dofs] += (cap / n - 1.0) * f


def _python_callback(m, d):
    """Same forces as the C callback, for machines without a compiler (serializes threads)."""
    try:
        _python_drive_cap(m, d)
        nid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, NUMERIC)
    except Exception:
        return
    if nid < 0:
        return
    a, n = m.numeric_adr[nid], m.numeric_size[nid]
    p = m.numeric_data[a:a + n]
    level, rho, cd, rot, nb = p[0], p[1], p[2], p[3], int(p[4])
    g = -m.opt.gravity[2]
    vel = np.zeros(6)
    for i in range(nb):
        b, r = int(p[5 + 2 * i]), p[6 + 2 * i]
        c = d.xipos[b]
        s = min(level - (c[2] - r), 2 * r)
        if s <= 0:
            continue
        vol = np.pi * s * s * (3 * r - s) / 3
        frac = vol / (4 / 3 * np.pi * r ** 3)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, b, vel, 0)
        w, v = vel[:3], vel[3:]
        k = 0.5 * rho * cd * np.pi * r * r * frac * np.linalg.norm(v)
        f = -k * v + np.array([0.0, 0.0, rho * g * vol])
        mujoco.mj_applyFT(m, d, f, -rot * frac * w, c.copy(), b, d.qfrc_passive)


def install() -> str:
    """Install the passive callback for this process (idempotent). Returns 'c' or 'python'."""
    if _installed["kind"]:
        return _installed["kind"]
    try:
        lib = ctypes.CDLL(str(_compile()))
        fn = lib.hot_water_passive
        mujoco.set_mjcb_passive(fn)
        _installed.update(kind="c", lib=lib, fn=fn)
    except (RuntimeError, OSError, TypeError, FileNotFoundError):
        mujoco.set_mjcb_passive(_python_callback)
        _installed.update(kind="python", fn=_python_callback)
    return _installed["kind"]


def configure(m: mujoco.MjModel, level: float, density: float, drag: float, rot_damping: float, balls):
    """Fill the model's hot_water numeric: balls = [(body_id, radius), ...]."""
    nid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, NUMERIC)
    a, n = m.numeric_adr[nid], m.numeric_size[nid]
    vals = [level, density, drag, rot_damping, len(balls)] + [x for b, r in balls for x in (float(b), float(r))]
    if len(vals) > n:
        raise ValueError("hot_water numeric too small for the listed balls")
    m.numeric_data[a:a + len(vals)] = vals


def configure_drive_cap(m: mujoco.MjModel, cap: float, kp: float, kv: float, dofs, actuators):
    """Fill the model's hot_drive_cap numeric for its three slides."""
    nid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, DRIVE_CAP)
    a = m.numeric_adr[nid]
    vals = [cap, kp, kv] + [x for dof, act in zip(dofs, actuators) for x in (float(dof), float(act))]
    m.numeric_data[a:a + len(vals)] = vals
