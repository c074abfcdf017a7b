#!/usr/bin/env python3
"""Example client of `nbvgrasp serve` (docs/REPLAY.md), standard library only.

Streams the frames of a recording folder (the project layout: meta.json + frames.jsonl, e.g. what
`nbvgrasp trial --record` writes) to the planner as a robot driver would, and prints what the
planner answers: the next-best view to drive the camera to, or the grasp to execute.

  # the planner as a child process on stdin/stdout
  examples/serve_client.py RECORDING -- build/cli/nbvgrasp serve --meta RECORDING/meta.json
  # or a planner already listening on a UNIX socket (nbvgrasp serve ... --socket /tmp/nbv.sock)
  examples/serve_client.py RECORDING --socket /tmp/nbv.sock

--inline sends the PNG images base64-encoded in the message instead of as file paths (what a
driver on another file system does). A real driver sends its own frames: the depth image, the
camera pose in the robot base frame (or the flange pose, with the planner started with
--camera-calibration), the detector's masks, and tick=true once per policy period.
"""

import argparse
import base64
import json
import os
import socket
import subprocess
import sys


def image_field(path, inline):
    if inline and path.endswith(".png"):
        with open(path, "rb") as f:
            return {"png_base64": base64.b64encode(f.read()).decode("ascii")}
    return {"path": os.path.abspath(path)}


def frame_messages(recording, inline):
    """Yields one serve message per line of RECORDING/frames.jsonl."""
    with open(os.path.join(recording, "frames.jsonl")) as f:
        for line in f:
            if not line.strip():
                continue
            frame = json.loads(line)
            msg = {"type": "frame", "id": frame["id"], "tick": frame.get("tick", True)}
            msg["depth"] = image_field(os.path.join(recording, frame["depth"]), inline)
            for key in ("T_base_camera", "T_base_flange"):
                if key in frame:
                    msg[key] = frame[key]
            detections = []
            if "detections" in frame:
                det_path = os.path.join(recording, frame["detections"])
                with open(det_path) as d:
                    for det in json.load(d):
                        mask = os.path.join(os.path.dirname(det_path), det["mask"])
                        detections.append({"class": det["class"], "confidence": det["confidence"],
                                           "mask": image_field(mask, inline)})
            msg["detections"] = detections
            yield msg


class StdioPlanner:
    def __init__(self, command):
        self.proc = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)

    def ask(self, msg):
        self.proc.stdin.write(json.dumps(msg) + "\n")
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())

    def close(self):
        self.proc.stdin.close()
        return self.proc.wait()


class SocketPlanner:
    def __init__(self, path):
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.sock.connect(path)
        self.reader = self.sock.makefile("r")

    def ask(self, msg):
        self.sock.sendall((json.dumps(msg) + "\n").encode())
        return json.loads(self.reader.readline())

    def close(self):
        self.sock.close()
        return 0


def describe(reply):
    if reply["type"] == "error":
        return "error (line %d): %s" % (reply["line"], reply["message"])
    if reply["type"] != "result":
        return json.dumps(reply)
    m = reply["map"]
    text = "frame %s: %d observed voxels, %d target voxels" % (reply["id"], m["observed_voxels"], m["target_voxels"])
    policy = reply.get("policy")
    if policy is None:
        return text + " (fused, no tick)"
    text += "; tick %d: %d valid grasps, stability %d/%d -> %s" % (
        policy["view"], len(policy["valid_grasps"]), policy["stability"]["support"], policy["stability"]["window"],
        policy["decision"])
    if policy["decision"].startswith("move"):
        v = policy["next_view"]
        text += " to candidate %d at (%.3f, %.3f, %.3f)" % (v["candidate"], *v["position"])
    if policy["grasp"] is not None:
        g = policy["grasp"]
        text += ": grasp at (%.3f, %.3f, %.3f), width %.3f m, quality %.2f" % (*g["position"], g["width"], g["quality"])
    return text


def main():
    argv = sys.argv[1:]
    command = []
    if "--" in argv:
        command = argv[argv.index("--") + 1:]
        argv = argv[:argv.index("--")]
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("recording", help="recording folder (meta.json + frames.jsonl)")
    parser.add_argument("--socket", help="UNIX socket of a running `nbvgrasp serve --socket PATH`")
    parser.add_argument("--inline", action="store_true", help="send PNGs base64-encoded instead of as paths")
    args = parser.parse_args(argv)
    if bool(args.socket) == bool(command):
        parser.error("give either --socket PATH or the serve command after --")
    planner = SocketPlanner(args.socket) if args.socket else StdioPlanner(command)
    for msg in frame_messages(args.recording, args.inline):
        reply = planner.ask(msg)
        print(describe(reply))
        policy = reply.get("policy") or {}
        if policy.get("decision", "").startswith("grasp"):
            break  # a robot would now execute the grasp
    print(json.dumps(planner.ask({"type": "quit"})))
    return planner.close()


if __name__ == "__main__":
    sys.exit(main())
