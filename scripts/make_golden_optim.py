#!/usr/bin/python3
"""Golden data for parallax/optim: PyTorch's optimizers, losses and clipping, and the thesis LR schedules.

Writes tests/data/optim_golden.json, read by tests/optim/*_test.cpp. Run from the repository root:
    /usr/bin/python3 scripts/make_golden_optim.py
Needs python3-torch (Debian's 1.13). timm is not installed, so the timm 0.4.12 CosineLRScheduler
formula is coded from SPEC §2 here, and cross-checked against torch.optim.lr_scheduler where a
built-in gives the same numbers (ExponentialLR; LinearLR + CosineAnnealingLR for the shifted form).
"""
import json
import math
import os
import sys

import torch

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "data", "optim_golden.json")

# The parameters of the C++ mock net, in visit order. "2.weight" has 45 elements so the SIMD body
# and the scalar tail of the Adam kernel both run.
PARAMS = [
    ("0.weight", [3, 4]),
    ("0.bias", [3]),
    ("1.norm.weight", [4]),
    ("1.relative_position_bias_table", [5, 2]),
    ("2.weight", [5, 9]),
]
STEPS = 4
KEEP = (1, STEPS - 1)  # parameters are stored after steps 2 and 4 (size budget: < 100 KB)


def is_no_decay(name, shape):
    # Swin's set_weight_decay as the thesis code runs it (SPEC §2): 1-D or ".bias"; the table decays.
    return len(shape) == 1 or name.endswith(".bias")


def flat(t):
    return [float(v) for v in t.detach().reshape(-1).tolist()]


def make_inputs():
    g = torch.Generator().manual_seed(1234)
    values = {n: torch.randn(s, generator=g, dtype=torch.float64) for n, s in PARAMS}
    grads = [{n: torch.randn(s, generator=g, dtype=torch.float64) for n, s in PARAMS} for _ in range(STEPS)]
    return values, grads


def run_optimizer(make, values, grads, dtype, lrs=None):
    """Runs STEPS steps; returns the parameters after each step and the final state by parallax's names."""
    params = {n: torch.nn.Parameter(values[n].to(dtype).clone()) for n, _ in PARAMS}
    opt = make(params)
    after = []
    for k in range(STEPS):
        if lrs is not None:
            for group in opt.param_groups:
                group["lr"] = lrs[k]
        for n, _ in PARAMS:
            params[n].grad = grads[k][n].to(dtype).clone()
        opt.step()
        if k in KEEP:
            after.append({"step": k + 1, "values": {n: flat(params[n]) for n, _ in PARAMS}})
    state = {}
    for n, _ in PARAMS:
        st = opt.state[params[n]]
        for key, v in st.items():
            if key == "step":
                state[n + ".step"] = int(v.item()) if torch.is_tensor(v) else int(v)
            elif v is not None:
                state[n + "." + key] = flat(v)
        # torch.optim.SGD keeps no counter (it tests momentum_buffer is None); parallax's counts steps.
        state.setdefault(n + ".step", STEPS)
    return {"after": after, "state": state}


def groups(params, decay_wd, no_decay_extra=None):
    decay = [params[n] for n, s in PARAMS if not is_no_decay(n, s)]
    no_decay = [params[n] for n, s in PARAMS if is_no_decay(n, s)]
    nd = {"params": no_decay, "weight_decay": 0.0}
    if no_decay_extra:
        nd.update(no_decay_extra)
    return [{"params": decay, "weight_decay": decay_wd}, nd]


def optimizer_cases(values, grads):
    lrs = [0.1, 0.05, 0.02, 0.01]
    cases = {
        # SGD: momentum 0.9, coupled wd 0.01 on the decay group only.
        "sgd_momentum": dict(
            options={"lr": 0.1, "momentum": 0.9, "dampening": 0.0, "weight_decay": 0.01, "nesterov": False},
            groups="weight_decay", lrs=None,
            make=lambda p: torch.optim.SGD(groups(p, 0.01), lr=0.1, momentum=0.9, weight_decay=0.01)),
        # Nesterov, one group.
        "sgd_nesterov": dict(
            options={"lr": 0.05, "momentum": 0.8, "dampening": 0.0, "weight_decay": 0.001, "nesterov": True},
            groups="none", lrs=None,
            make=lambda p: torch.optim.SGD(list(p.values()), lr=0.05, momentum=0.8, weight_decay=0.001,
                                           nesterov=True)),
        # Dampening: the first step copies d_p, the later ones damp it.
        "sgd_dampening": dict(
            options={"lr": 0.1, "momentum": 0.5, "dampening": 0.3, "weight_decay": 0.0, "nesterov": False},
            groups="none", lrs=None,
            make=lambda p: torch.optim.SGD(list(p.values()), lr=0.1, momentum=0.5, dampening=0.3)),
        # Adam: coupled wd on the decay group; the no-decay group overrides lr.
        "adam": dict(
            options={"lr": 0.05, "beta1": 0.9, "beta2": 0.999, "eps": 1e-8, "weight_decay": 0.01},
            groups="weight_decay", no_decay_lr=0.02, lrs=None,
            make=lambda p: torch.optim.Adam(groups(p, 0.01, {"lr": 0.02}), lr=0.05, betas=(0.9, 0.999),
                                            eps=1e-8, weight_decay=0.01)),
        # AdamW as the thesis builds it (two groups, wd 0.05), lr set before every step as a scheduler does.
        "adamw": dict(
            options={"lr": 0.1, "beta1": 0.9, "beta2": 0.999, "eps": 1e-8, "weight_decay": 0.05},
            groups="weight_decay", lrs=lrs,
            make=lambda p: torch.optim.AdamW(groups(p, 0.05), lr=0.1, betas=(0.9, 0.999), eps=1e-8,
                                             weight_decay=0.05)),
        # AdamW with PPO's settings (SPEC Decision 18) and unusual betas, one group.
        "adamw_ppo": dict(
            options={"lr": 3e-2, "beta1": 0.8, "beta2": 0.95, "eps": 1e-5, "weight_decay": 0.01},
            groups="none", lrs=None,
            make=lambda p: torch.optim.AdamW(list(p.values()), lr=3e-2, betas=(0.8, 0.95), eps=1e-5,
                                             weight_decay=0.01)),
    }
    out = {}
    for name, c in cases.items():
        entry = {"options": c["options"], "groups": c["groups"], "lrs": c["lrs"]}
        if "no_decay_lr" in c:
            entry["no_decay_lr"] = c["no_decay_lr"]
        for tag, dtype in (("f32", torch.float32), ("f64", torch.float64)):
            entry[tag] = run_optimizer(c["make"], values, grads, dtype, c["lrs"])
        del entry["f32"]["after"][0]  # float32 keeps the last step only
        out[name] = entry
    return out


# ---- schedules ---------------------------------------------------------------------------------

def timm_cosine(t, base_lr, warmup_lr, min_lr, W, T):
    """timm 0.4.12 CosineLRScheduler._get_lr with t_mul=1, decay_rate=1, cycle_limit=1, warmup_prefix=False."""
    if t < W:
        return warmup_lr + t * ((base_lr - warmup_lr) / W)
    i = t // T
    t_curr = t - T * i
    if i < 1:
        return min_lr + 0.5 * (base_lr - min_lr) * (1 + math.cos(math.pi * t_curr / T))
    return min_lr


def shifted_cosine(t, base_lr, warmup_lr, min_lr, W, T):
    if t < W:
        return warmup_lr + t * ((base_lr - warmup_lr) / W)
    if t >= T:
        return min_lr
    return min_lr + 0.5 * (base_lr - min_lr) * (1 + math.cos(math.pi * (t - W) / (T - W)))


def torch_lrs(make_sched, base_lr, n):
    p = torch.nn.Parameter(torch.zeros(1))
    opt = torch.optim.SGD([p], lr=base_lr)
    sched = make_sched(opt)
    lrs = []
    for _ in range(n):
        lrs.append(opt.param_groups[0]["lr"])
        opt.step()
        sched.step()
    return lrs


def close(a, b, rel):
    return abs(a - b) <= rel * max(abs(a), abs(b))


def schedule_cases():
    base, warm, mn, W, T = 5e-4, 5e-7, 5e-6, 100, 600
    points = [0, 1, 50, 99, 100, 101, 250, 300, 599, 600, 601, 5000]
    cfg = {"base_lr": base, "warmup_lr": warm, "min_lr": mn, "warmup_steps": W, "total_steps": T}
    out = {
        "warmup_cosine": {**cfg, "shifted": False,
                          "points": [[t, timm_cosine(t, base, warm, mn, W, T)] for t in points]},
        "warmup_cosine_shifted": {**cfg, "shifted": True,
                                  "points": [[t, shifted_cosine(t, base, warm, mn, W, T)] for t in points]},
    }
    # Cross-check the shifted form: LinearLR(warmup) then CosineAnnealingLR(T - W, min) give the same
    # numbers up to the chained-form rounding of CosineAnnealingLR.
    n = T + 50
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = torch_lrs(lambda o: torch.optim.lr_scheduler.SequentialLR(o, [
            torch.optim.lr_scheduler.LinearLR(o, start_factor=warm / base, end_factor=1.0, total_iters=W),
            torch.optim.lr_scheduler.CosineAnnealingLR(o, T_max=T - W, eta_min=mn)], milestones=[W]), base, n)
    worst = max(abs(ref[t] - shifted_cosine(t, base, warm, mn, W, T)) / shifted_cosine(t, base, warm, mn, W, T)
                for t in range(T + 1))
    if worst > 1e-9:
        sys.exit(f"shifted warmup-cosine disagrees with LinearLR + CosineAnnealingLR: worst relative {worst:.3g}")
    out["warmup_cosine_shifted"]["torch_cross_check_worst_rel"] = worst
    # The unshifted form jumps at W; the check is against the formula of SPEC §2 (W/T = 1/6 -> 4.67e-4).
    spec_jump = mn + 0.5 * (base - mn) * (1 + math.cos(math.pi / 6))
    assert close(timm_cosine(W, base, warm, mn, W, T), spec_jump, 1e-15)

    a, b, N = 1e-3, 1e-6, 1000
    exp_points = [0, 1, 2, 500, 999, 1000, 1001, 10 ** 6]
    exp_vals = [[k, a * (b / a) ** (k / N) if k < N else b] for k in exp_points]
    gamma = (b / a) ** (1 / N)
    ref = torch_lrs(lambda o: torch.optim.lr_scheduler.ExponentialLR(o, gamma=gamma), a, N + 1)
    worst = max(abs(ref[k] - a * (b / a) ** (k / N)) / (a * (b / a) ** (k / N)) for k in range(N + 1))
    if worst > 1e-9:
        sys.exit(f"exponential decay disagrees with ExponentialLR: worst relative {worst:.3g}")
    out["exponential"] = {"from": a, "to": b, "steps": N, "factor": gamma, "points": exp_vals,
                          "torch_cross_check_worst_rel": worst}
    return out


# ---- clipping ----------------------------------------------------------------------------------

def clip_cases(values, grads):
    out = {}
    for tag, dtype in (("f32", torch.float32), ("f64", torch.float64)):
        cases = []
        for max_norm in (1.0, 1e3):
            params = [torch.nn.Parameter(values[n].to(dtype).clone()) for n, _ in PARAMS]
            for p, (n, _) in zip(params, PARAMS):
                p.grad = grads[0][n].to(dtype).clone()
            total = torch.nn.utils.clip_grad_norm_(params, max_norm)
            cases.append({"max_norm": max_norm, "total": float(total),
                          "grads_after": {n: flat(p.grad) for p, (n, _) in zip(params, PARAMS)}})
        out[tag] = cases
    return out


# ---- losses ------------------------------------------------------------------------------------

def loss_cases():
    g = torch.Generator().manual_seed(99)
    shape = [2, 3, 2, 5]  # batch 2 of Shape<3, 2, 5>
    target = torch.rand(shape, generator=g, dtype=torch.float64)
    pred01 = torch.rand(shape, generator=g, dtype=torch.float64)      # images: |d| < 1
    wide = (torch.randn(shape, generator=g, dtype=torch.float64) * 1.5)  # both branches of Smooth L1
    pred01.view(-1)[7] = target.view(-1)[7]  # d = 0: torch.sign gives L1 a zero gradient there
    wide.view(-1)[7] = target.view(-1)[7]
    out = {"shape": shape, "target": flat(target), "cases": []}
    fns = {
        "l1": lambda p, t: torch.nn.functional.l1_loss(p, t),
        "mse": lambda p, t: torch.nn.functional.mse_loss(p, t),
        "smooth_l1_beta1": lambda p, t: torch.nn.functional.smooth_l1_loss(p, t, beta=1.0),
        "smooth_l1_beta0.5": lambda p, t: torch.nn.functional.smooth_l1_loss(p, t, beta=0.5),
        "smooth_l1_beta0": lambda p, t: torch.nn.functional.smooth_l1_loss(p, t, beta=0.0),
    }
    for pname, pred in (("images", pred01), ("wide", wide)):
        case = {"pred_name": pname, "pred": flat(pred), "losses": {}}
        for lname, fn in fns.items():
            p = pred.clone().requires_grad_(True)
            loss = fn(p, target)
            loss.backward()
            grad = p.grad.clone()
            if lname == "smooth_l1_beta0":
                # torch 1.13's smooth_l1 backward with beta = 0 gives -1/N at d = 0, where l1_loss gives 0
                # (torch.sign). parallax follows l1_loss there (beta 0 "is L1"); everywhere else they agree.
                zero = (pred - target) == 0
                assert zero.sum() == 1 and torch.all(grad[zero] == -1.0 / pred.numel())
                grad[zero] = 0.0
            case["losses"][lname] = {"value": float(loss), "grad": flat(grad)}
        out["cases"].append(case)
    return out


def main():
    torch.set_num_threads(1)
    values, grads = make_inputs()
    data = {
        "generator": "scripts/make_golden_optim.py",
        "torch": torch.__version__,
        "params": [{"name": n, "shape": s, "value": flat(values[n])} for n, s in PARAMS],
        "grads": [{n: flat(gr[n]) for n, _ in PARAMS} for gr in grads],
        "optimizers": optimizer_cases(values, grads),
        "schedules": schedule_cases(),
        "clip": clip_cases(values, grads),
        "losses": loss_cases(),
    }
    with open(OUT + ".tmp", "w") as f:
        json.dump(data, f, indent=None, separators=(",", ":"))
        f.write("\n")
    os.replace(OUT + ".tmp", OUT)
    print(f"wrote {os.path.relpath(OUT)} ({os.path.getsize(OUT)} bytes)")


if __name__ == "__main__":
    main()
