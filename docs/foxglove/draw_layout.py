"""Draws what docs/foxglove/rodr.json shows, from what a client of rodr-view received: the layout's
tree of panels, each Plot panel's message paths against its x axis (a field, or the receive
time), the Parameters panel's
values and the last message of a Raw Messages panel. The README's picture of the layout is made
with it (the command is in the README); it reads the JSON lines of interop/foxglove/client.mjs
run with `--dump '*' --get-params`.

    python docs/foxglove/draw_layout.py LAYOUT.json CLIENT.jsonl OUT.png
"""

import json
import re
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def rects(node, x, y, w, h, out):
    """Panel id -> (x, y, w, h) in figure fractions, y from the top."""
    if isinstance(node, str):
        out[node] = (x, y, w, h)
        return
    p = node.get("splitPercentage", 50) / 100
    if node["direction"] == "row":
        rects(node["first"], x, y, w * p, h, out)
        rects(node["second"], x + w * p, y, w * (1 - p), h, out)
    else:
        rects(node["first"], x, y, w, h * p, out)
        rects(node["second"], x, y + h * p, w, h * (1 - p), out)


def value(msg, path):
    """`field[0].sub` of a decoded message."""
    v = msg
    for name, index in re.findall(r"([A-Za-z_0-9]+)(?:\[(\d+)\])?", path):
        v = v[name]
        if index:
            v = v[int(index)]
    return v


def main(layout_path, client_path, out_path):
    layout = json.load(open(layout_path))
    lines = [json.loads(l) for l in open(client_path)]
    msgs = [l for l in lines if l.get("ev") == "msg"]
    params = next((l["parameters"] for l in lines if l.get("ev") == "parameters"), [])
    t0 = min(int(m["t"]) for m in msgs)
    boxes = {}
    rects(layout["layout"], 0, 0, 1, 1, boxes)
    fig = plt.figure(figsize=(16, 9), dpi=100)
    for pid, (x, y, w, h) in boxes.items():
        cfg = layout["configById"][pid]
        kind = pid.split("!")[0]
        ax = fig.add_axes([x + 0.045 * w + 0.01, 1 - y - h + 0.09 * h, w * 0.9, h * 0.78])
        ax.set_title(cfg.get("title", cfg.get("topicPath", kind)), fontsize=9)
        if kind == "Plot":
            x_path = cfg.get("xAxisPath", {}).get("value") if cfg.get("xAxisVal") == "custom" else None
            for s in cfg["paths"]:
                topic, path = s["value"].split(".", 1)
                on = [m for m in msgs if m["topic"] == topic]
                if x_path:  # the panel's x: a field of the same message
                    xs = [value(m["msg"], x_path.split(".", 1)[1]) for m in on]
                else:
                    xs = [(int(m["t"]) - t0) * 1e-9 for m in on]
                ax.plot(xs, [value(m["msg"], path) for m in on], label=s.get("label", s["value"]), lw=1)
            ax.legend(fontsize=7, loc="upper right")
            ax.tick_params(labelsize=7)
            ax.set_xlabel(x_path or "receive time, s", fontsize=7)
        else:
            ax.axis("off")
            if kind == "Parameters":
                shown = [p for p in params if not p["name"].startswith(("realtime.", "qos.", "rtomndr.", "pd."))]
                text = "\n".join(f"{p['name']}: {json.dumps(p.get('value'))[:48]}" for p in shown[:22])
            else:
                last = [m for m in msgs if m["topic"] == cfg.get("topicPath")]
                text = json.dumps(last[-1]["msg"], indent=1)[:900] if last else "(none)"
            ax.text(0, 1, text, va="top", family="monospace", fontsize=6.5, transform=ax.transAxes)
    fig.savefig(out_path)


if __name__ == "__main__":
    main(*sys.argv[1:4])
