#!/usr/bin/env python3
"""Summarises scripts/specular_study.sh's JSON files as the markdown tables of docs/verification.md."""
import json, sys, pathlib

out = pathlib.Path(sys.argv[1])
scenes = ["canopy", "slot", "corner", "openings", "ring", "cave", "stairs", "torus-knot", "bowl", "well", "sphere"]
models = ["phong", "phong-lagarde", "phong-cone", "phong-caps"]
for terms in ["specular", "all"]:
    print(f"\n#### {terms}\n")
    print("| scene | n | " + " | ".join(models) + " | caps ÷ Lagarde |")
    print("|---|---|" + "---|" * (len(models) + 1))
    for s in scenes:
        p = out / f"{s}-{terms}.json"
        if not p.exists():
            continue
        d = json.loads(p.read_text())
        for e in d["exponents"]:
            r = {m: e["models"][m]["rmse_without_noise"] for m in models if m in e["models"]}
            ratio = r["phong-caps"] / r["phong-lagarde"] if r.get("phong-lagarde") else float("nan")
            print(f"| {s} | {e['n']:g} | " + " | ".join(f"{r[m]:.4f}" for m in models) + f" | {ratio:.2f} |")
