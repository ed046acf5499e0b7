"""A local stand-in for an OpenAI-compatible VLM server that answers with correct content in messy styles.

It speaks the chat-completions wire protocol (``POST /v1/chat/completions``, OpenAI's answer and error bodies,
``usage``, ``Retry-After``) and answers every planner call kind: it reads the request's structured-data block
(the JSON facts the prompts carry beside the prose and the image), rebuilds the planner request from it, and
computes the answer **with the offline planner's logic** (``services.planner.offline``). So it tests the
protocol, the prompts' data, the tolerant parsing and the failure handling of the ``openai`` backend end to end,
not a model: its content is as good as the offline planner's, by construction.

The answers come in a rotating mix of the styles real models write: bare JSON, a ```json fence after a
sentence, prose before and after, extra keys (``confidence``, ``description``), case slips (``"Push"``,
``"Target"``), aliases (``"plan"`` for ``"steps"``, ``"index": "2"``, ``"point"`` with numeric strings). The
first plan request of every episode (empty history) fails once, alternately with a 429 (``Retry-After: 0``)
and a 500, so every task exercises the retry path (the identical retry then succeeds; two trials whose first
requests are byte-identical share one failure). Token counts are the stand-in's estimate: prompt text at 4
characters per token plus OpenAI's high-detail image formula (85 + 170 per 512 px tile), completion text at 4
characters per token.

Run it alone for a benchmark::

    python -m tests.planner.vlm_standin --port 8765
    PLANNER_OPENAI_BASE_URL=http://127.0.0.1:8765/v1 PLANNER_OPENAI_API_KEY=standin \\
        adaptpnp bench --planner openai --tasks all --trials 3
"""

from __future__ import annotations

import argparse
import base64
import json
import math
import re
import struct
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import uvicorn
from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse

from adaptpnp.contracts import (
    AttemptRecord,
    CandidateView,
    EncodedImage,
    ErrorInfo,
    Observation,
    PlanRequest,
    PlanSkeleton,
    PlanStep,
    Pose,
    ReflectRequest,
    SceneDescription,
    SelectRequest,
)
from adaptpnp.contracts.grounding import GroundRequest
from adaptpnp.contracts.observation import CameraInfo, ObservationView
from services.planner.offline.backend import OfflineBackend

DATA_BLOCK = re.compile(r"The same facts as JSON[^\n]*\n```json\n(.*?)\n```", re.DOTALL)
#: The answer styles, in rotation.
STYLES = ("bare", "fenced", "prose", "extra_keys", "case_slips", "aliases")


def _png_size(data: bytes) -> tuple[int, int]:
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        return 1, 1
    width, height = struct.unpack(">II", data[16:24])
    return int(width), int(height)


def image_tokens(width: int, height: int) -> int:
    """OpenAI's high-detail estimate: fit in 2048x2048, shortest side at most 768, 170 per 512 px tile plus 85."""
    scale = min(1.0, 2048 / max(width, height))
    w, h = width * scale, height * scale
    scale = min(1.0, 768 / min(w, h))
    w, h = w * scale, h * scale
    return 85 + 170 * math.ceil(w / 512) * math.ceil(h / 512)


class StandIn:
    """The stand-in server's state (counters, recorded calls) and its ASGI app."""

    def __init__(self) -> None:
        self.offline = OfflineBackend()
        self.app = FastAPI()
        self.app.post("/v1/chat/completions")(self._completions)
        self.app.get("/v1/models")(self._models)
        self.lock = threading.Lock()
        self.answers = 0
        self.transient = 0
        self.failed_once: set[int] = set()
        self.calls: list[dict[str, Any]] = []  # kind, style, status per request

    async def _models(self) -> dict[str, Any]:
        return {"object": "list", "data": [{"id": "standin-vlm", "object": "model", "owned_by": "tests"}]}

    async def _completions(self, request: Request) -> JSONResponse:
        body = await request.json()
        messages = body.get("messages") or []
        text, images = _user_text_and_images(messages)
        kind = _kind(body, text)
        data = _data_block(text)
        with self.lock:
            key = hash(json.dumps(body, sort_keys=True))
            first_plan = kind == "plan" and not data.get("history") and not _is_reask(messages)
            if first_plan and key not in self.failed_once:  # an episode's first plan request: fail it once
                self.failed_once.add(key)
                self.transient += 1
                status = 429 if self.transient % 2 else 500
                self.calls.append({"kind": kind, "style": None, "status": status})
                headers = {"retry-after": "0"} if status == 429 else {}
                message = "Rate limit reached, retry shortly" if status == 429 else "The server had an error"
                return JSONResponse(
                    {"error": {"message": message, "type": "server_error", "param": None, "code": None}},
                    status,
                    headers=headers,
                )
            style = STYLES[self.answers % len(STYLES)]
            self.answers += 1
        answer = self._answer(kind, data, text, images)
        content = _styled(kind, answer, style)
        with self.lock:
            self.calls.append({"kind": kind, "style": style, "status": 200})
        prompt_tokens = sum(len(_text_of(m)) for m in messages) // 4 + sum(image_tokens(w, h) for w, h in images)
        completion_tokens = max(1, len(content) // 4)
        return JSONResponse(
            {
                "id": f"chatcmpl-standin-{self.answers}",
                "object": "chat.completion",
                "created": int(time.time()),
                "model": body.get("model", "standin-vlm"),
                "choices": [
                    {"index": 0, "message": {"role": "assistant", "content": content}, "finish_reason": "stop"}
                ],
                "usage": {
                    "prompt_tokens": prompt_tokens,
                    "completion_tokens": completion_tokens,
                    "total_tokens": prompt_tokens + completion_tokens,
                },
            }
        )

    def _answer(self, kind: str, data: dict[str, Any], text: str, images: list[tuple[int, int]]) -> dict[str, Any]:
        """The offline planner's answer to the request the prompt's data describes, in the prompt's answer shape."""
        scene = SceneDescription.model_validate({"text": "", **data["scene"]})
        instruction = _instruction(text)
        if kind == "plan":
            history = [AttemptRecord.model_validate(h) for h in data.get("history", [])]
            plan = self.offline.plan(
                PlanRequest(instruction=instruction, observation=_observation(scene), history=history)
            ).plan
            return {"reasoning": plan.reasoning, "steps": [s.model_dump(mode="json") for s in plan.steps]}
        if kind == "reflection":
            r = self.offline.reflect(
                ReflectRequest(
                    instruction=instruction,
                    plan=PlanSkeleton.model_validate(data["plan"]),
                    failed_step=data["failed_step"],
                    error=ErrorInfo.model_validate(data["error"]),
                    observation=_observation(scene),
                    history=[AttemptRecord.model_validate(h) for h in data.get("history", [])],
                )
            ).reflection
            return {"cause": r.cause, "advice": r.advice}
        if kind == "selection":
            views = [
                CandidateView(index=c["index"], pose=Pose.model_validate(c["pose"]), scores=c.get("scores") or {})
                for c in data["candidates"]
            ]
            chosen = self.offline.select(
                SelectRequest(
                    instruction=instruction,
                    step=PlanStep.model_validate(data["step"]),
                    next_step=PlanStep.model_validate(data["next_step"]) if data.get("next_step") else None,
                    candidates=views,
                    description=scene,
                )
            )
            return {"reasoning": chosen.reasoning, "index": chosen.index}
        cameras = {
            name: CameraInfo.model_validate({"view_matrix": [0.0] * 16, "projection_matrix": [0.0] * 16, **camera})
            for name, camera in (data.get("cameras") or {"scene": data["camera"]}).items()
        }
        sizes = images or [(c.intrinsics.width, c.intrinsics.height) for c in cameras.values()]
        obs = _observation(scene, cameras["scene"], *sizes[0])
        if "top" in cameras and len(sizes) > 1:
            obs.top = ObservationView(rgb=_png(*sizes[1]), camera=cameras["top"])
        g = self.offline.ground(GroundRequest(instruction=instruction, step=PlanStep.model_validate(data["step"]),
                                              observation=obs))  # fmt: skip
        answer = {"reasoning": g.reasoning, "region": g.region, "pixel": list(g.pixel)}
        return {**answer, "view": g.view} if g.view != "scene" else answer


# ---------------------------------------------------------------------------------------------- reading requests


def _text_of(message: dict[str, Any]) -> str:
    content = message.get("content")
    if isinstance(content, str):
        return content
    return "".join(p.get("text", "") for p in content or [] if isinstance(p, dict) and p.get("type") == "text")


def _user_text_and_images(messages: list[dict[str, Any]]) -> tuple[str, list[tuple[int, int]]]:
    """The first user message's text and the sizes of every image of the request."""
    text = next((_text_of(m) for m in messages if m.get("role") == "user"), "")
    images = []
    for m in messages:
        if isinstance(m.get("content"), list):
            for p in m["content"]:
                if isinstance(p, dict) and p.get("type") == "image_url":
                    url = p["image_url"]["url"]
                    images.append(_png_size(base64.b64decode(url.split(",", 1)[1])))
    return text, images


def _is_reask(messages: list[dict[str, Any]]) -> bool:
    return any(m.get("role") == "assistant" for m in messages)


def _kind(body: dict[str, Any], text: str) -> str:
    fmt = body.get("response_format") or {}
    if fmt.get("type") == "json_schema":
        return str(fmt["json_schema"]["name"])
    if "## Failure to explain" in text:
        return "reflection"
    if "## Choose a sub-goal pose" in text:
        return "selection"
    if "visual grounding model" in text:
        return "grounding"
    return "plan"


def _data_block(text: str) -> dict[str, Any]:
    m = DATA_BLOCK.search(text)
    if not m:
        raise ValueError("the prompt has no structured-data block")
    return json.loads(m.group(1))


def _instruction(text: str) -> str:
    m = re.search(r"<<<INSTRUCTION\n(.*?)\nINSTRUCTION>>>", text, re.DOTALL)
    return m.group(1).strip() if m else "Move the object to its target."


def _observation(
    scene: SceneDescription, camera: CameraInfo | None = None, width: int = 320, height: int = 240
) -> Observation:
    """An observation around the description (the offline logic reads the description and, to ground, the camera)."""
    if camera is None:
        camera = CameraInfo.model_validate(
            {
                "intrinsics": {"width": width, "height": height, "fx": 277.0, "fy": 277.0, "cx": 160.0, "cy": 120.0},
                "extrinsics": {"position": [0.5, 0.0, 1.2], "orientation": [1.0, 0.0, 0.0, 0.0]},
                "view_matrix": [0.0] * 16,
                "projection_matrix": [0.0] * 16,
            }
        )
    return Observation(rgb=_png(width, height), camera=camera, object_poses={}, description=scene)


def _png(width: int, height: int) -> EncodedImage:
    """A stand-in image of a size (the offline logic never looks at the pixels)."""
    return EncodedImage(width=width, height=height, data=base64.b64encode(b"\x89PNG\r\n\x1a\n").decode())


# ---------------------------------------------------------------------------------------------- messy styles


def _styled(kind: str, answer: dict[str, Any], style: str) -> str:
    """``answer`` written the way ``style`` says (always the same content)."""
    a = json.loads(json.dumps(answer))
    if style == "extra_keys":
        a["confidence"] = 0.87
        for step in a.get("steps", []):
            step["description"] = f"{step['primitive']} the {step.get('object') or 'hand'}"
    elif style == "case_slips":
        for step in a.get("steps", []):
            step["primitive"] = step["primitive"].capitalize()
            if isinstance(step.get("params", {}).get("place"), str):
                step["params"]["place"] = step["params"]["place"].title()
    elif style == "aliases":
        if kind == "plan":
            a = {"reasoning": a["reasoning"], "plan": a["steps"]}
        elif kind == "selection":
            a["index"] = str(a["index"])
        elif kind == "grounding":
            a["point"] = [f"{v:.1f}" for v in a.pop("pixel")]
        elif kind == "reflection":
            a = {"reflection": a, "severity": "high"}
    text = json.dumps(a, indent=1 if style in ("fenced", "prose") else None)
    if style == "fenced":
        return f"Here is my answer:\n```json\n{text}\n```"
    if style == "prose":
        return f"Looking at the image and the description, this is what I propose.\n{text}\nLet me know if it fails."
    return text


# ---------------------------------------------------------------------------------------------- serving


@contextmanager
def serve(standin: StandIn, port: int | None = None) -> Iterator[str]:
    """Run ``standin`` with uvicorn on a loopback port (a free one by default); yields its base URL."""
    from tests.helpers import free_port

    port = port or free_port()
    server = uvicorn.Server(uvicorn.Config(standin.app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 10
    while not server.started:
        if time.monotonic() > deadline or not thread.is_alive():
            raise RuntimeError("VLM stand-in server did not start")
        time.sleep(0.01)
    try:
        yield f"http://127.0.0.1:{port}/v1"
    finally:
        server.should_exit = True
        thread.join(timeout=10)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--port", type=int, default=8765)
    args = parser.parse_args()
    standin = StandIn()
    print(f"VLM stand-in on http://127.0.0.1:{args.port}/v1", flush=True)
    uvicorn.run(standin.app, host="127.0.0.1", port=args.port, log_level="warning")


if __name__ == "__main__":
    main()
