"""Markdown of the grasp report (``evaluation.reports.grasp``): measured figures against the issue's targets."""

from __future__ import annotations

import math

TARGET_ACC, TARGET_PHYS, TARGET_FPS = 0.97, 0.95, 20.0
ROW_NAMES = {"iaffga": "IAFFGA (focal)", "affga": "AFFGA (BCE)", "grconvnet": "GR-ConvNet"}
PAPER = {"iaffga": "90.2 / 57.2 fps (GPU)", "affga": "88.7 / 55.5 fps (GPU)", "grconvnet": "-"}


def _pct(x: float) -> str:
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.2f}"


def _ms(pair) -> str:
    m, s = pair
    return f"{100 * m:.2f} ± {100 * s:.2f}" if not math.isnan(s) else f"{100 * m:.2f} (1 seed)"


def _verdict(ok: bool) -> str:
    return "met" if ok else "**not met**"


def render_main(m: dict) -> list[str]:
    L = ["## Model", "", f"- checkpoint: `{m['checkpoint']}`", f"- network: `{m['card'].get('net')}`",
         f"- loss: `{m['card'].get('loss')}`", f"- data: {m['card'].get('data_version')}",
         f"- input: `{m['card'].get('input', {}).get('form')}` {m['card'].get('input', {}).get('size')} px, "
         f"fill {m['card'].get('input', {}).get('fill')}", f"- parameters: {m['card'].get('parameters')}", ""]  # fmt: skip
    sp = m["speed"]
    L += ["## Measured against the targets", "", "| what | measured | target | |", "| --- | --- | --- | --- |"]
    dc = m.get("depth_check")
    if dc:
        net = dc["rect_acc_net_top1"]
        L.append(f"| rectangle metric, the network's top-1 alone (the paper's measure), {m['n_positive']} test targets "
                 f"with a positive grasp | {_pct(net)} % | >= 97 % | {_verdict(net >= TARGET_ACC)} |")  # fmt: skip
    which = (f"top-{dc['top_k']} re-ordered by the depth check (`report.depth_check`; {dc['picked_below_top1']} "
             f"picks below the network's top-1, {dc['all_blocked']} targets with every candidate blocked, "
             f"{dc.get('slid', 0)} of them picked slid along the jaws; a perfect "
             f"choice among the candidates would score {_pct(dc.get('rect_acc_best_candidate'))} %)"
             if dc else "top-1")  # fmt: skip
    L.append(f"| rectangle metric, {which}, {m['n_positive']} test targets with a positive grasp | "
             f"{_pct(m['rect_acc'])} % | >= 97 % | {_verdict(m['rect_acc'] >= TARGET_ACC)} |")  # fmt: skip
    phys = m.get("physical", {}).get("positive")
    if phys:
        margin = (m["physical"].get("trial_params") or {}).get("margin_m")
        opening = f" (opening = width + {1000 * margin:.0f} mm)" if margin is not None else ""
        L.append(f"| physical success of the {'depth-checked pick' if dc else 'top-1 grasp'}, {phys['n']} targets"
                 f"{opening} | {_pct(phys['success_rate'])} % | >= 95 % | {_verdict(phys['success_rate'] >= TARGET_PHYS)} |")  # fmt: skip
    L.append(f"| fps, onnxruntime {sp['threads']} threads, crop + network + decode, 320x320 | {sp['fps_full']:.1f} "
             f"({sp['ms_full']:.1f} ms; network alone {sp['ms_network']:.1f} ms) | >= 20 | "
             f"{_verdict(sp['fps_full'] >= TARGET_FPS)} |")  # fmt: skip
    if m.get("wrong_top1"):
        what = "depth-checked pick" if dc else "top-1 grasp"
        L += ["", f"Wrong {what}s on targets with a positive, by the labelled grasp they match (a grasp the "
              "generator labelled but ruled out):", "", f"| wrong {what} | targets |", "| --- | ---: |"]
        L += [f"| {k} | {v} |" for k, v in m["wrong_top1"].items()]
    if m.get("positive_no_grasp"):
        L += ["", f"Targets with a positive grasp that got no grasp (counted wrong): {m['positive_no_grasp']}"]
    L += ["", f"Machine load while timing: `{sp['uptime']}` (2 cores shared; process CPU time per detect_on_target "
          f"call plus one network-only call: {sp.get('cpu_ms_per_frame_and_network', float('nan')):.1f} ms)", ""]
    L += ["## Targets without a positive grasp (their own category)", "",
          f"- {m['n_no_positive']} test targets have no grasp that is on top and collision-free; the detector still "
          f"proposed a grasp on {m['no_positive_proposed']} of them (it is not trained to refuse)."]  # fmt: skip
    npos = m.get("physical", {}).get("no_positive")
    if npos:
        L.append(f"- trialled: {npos['n']}, held: {_pct(npos['success_rate'])} %; failures {npos['failures']}")
    L.append("")
    if phys:
        a = phys["agreement"]
        L += ["## Rectangle metric vs physical trial (same targets)", "",
              "| | physical success | physical failure |", "| --- | --- | --- |",
              f"| rectangle correct | {a['rect_ok_phys_ok']} | {a['rect_ok_phys_fail']} |",
              f"| rectangle wrong | {a['rect_fail_phys_ok']} | {a['rect_fail_phys_fail']} |", "",
              f"The two disagree on {_pct(phys['disagreement_rate'])} % of the trialled targets "
              f"(rectangle metric on them {_pct(phys['rect_acc_same_targets'])} %). Failure reasons: "
              f"{phys['failures']}.", ""]  # fmt: skip
    return L


def render_study(s: dict) -> list[str]:
    L = ["## Table 3: grasp networks at one budget", "", f"Budget (every row): `{' '.join(s['budget'])}`", "",
         "| method | seeds | rectangle metric (%) | physical success (%) | disagreement (%) | fps (2 threads) | "
         "train min | paper (%) |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    for model, row in s["aggregate"].items():
        phys = _ms(row["physical"]) if "physical" in row else "-"
        dis = _ms(row["disagreement"]) if "disagreement" in row else "-"
        fps_m, fps_s = row["fps"]
        L.append(f"| {ROW_NAMES.get(model, model)} | {row['seeds']} | {_ms(row['rect_acc'])} | {phys} | {dis} | "
                 f"{fps_m:.1f} | {row['train_min'][0]:.1f} | {PAPER.get(model, '-')} |")  # fmt: skip
    L += ["", "mean ± s.d. over seeds (sample s.d.); physical trials on a seeded subset of the test targets "
          "(counts per run: " + ", ".join(f"{m}: {r.get('physical_n')}" for m, r in s["aggregate"].items()) + ").", ""]
    loads = sorted({r["speed"].get("uptime", "?") for rs in s["runs"].values() for r in rs})
    retimed = any("speed_at_scoring" in r for rs in s["runs"].values() for r in rs)
    L += [("fps: every run's exported model timed again in this call, one after the other"
           if retimed else "fps: as each run was scored") + f" (load: `{'`, `'.join(loads[-2:])}`).", ""]
    return L


def render_speed(sc: dict) -> list[str]:
    L = ["## onnxruntime speed of other configurations (untrained weights, decode included)", "",
         "| configuration | parameters (M) | ms | fps | process CPU ms |", "| --- | --- | --- | --- | --- |"]  # fmt: skip
    for name, r in sc.items():
        L.append(f"| {name} ({r['size']}x{r['size']}, {r['threads']} threads) | {r['parameters'] / 1e6:.2f} | "
                 f"{r['ms']:.1f} | {r['fps']:.2f} | {r.get('cpu_ms', float('nan')):.1f} |")  # fmt: skip
    L += ["", f"Load: `{next(iter(sc.values()))['uptime']}`", ""]
    return L


def render(result: dict) -> str:
    L = ["# Grasp detection report", "", f"Data: `{result['data_root']}` split `{result['split']}`", ""]
    if "main" in result:
        L += render_main(result["main"])
    if "study" in result:
        L += render_study(result["study"])
    if "speed_configs" in result:
        L += render_speed(result["speed_configs"])
    return "\n".join(L) + "\n"
