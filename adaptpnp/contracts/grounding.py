"""Region reasoning and 2D grounding: the planner's ``POST /v1/ground`` request and answer.

The gateway asks the planner to ground a plan step's place word (``params["place"]``, e.g.
``"nearest table edge"``) in the current observation: the planner describes the region in words
and names one pixel (u, v) of the observation image on it. The gateway back-projects that pixel
through the observation's depth image and camera to the world anchor the twin samples around.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from adaptpnp.contracts.common import Contract, FiniteFloat
from adaptpnp.contracts.observation import Observation, ViewName
from adaptpnp.contracts.plan import ModelUsage, PlanStep

PixelCoordinate = Annotated[float, Field(ge=0.0, le=4096.0, allow_inf_nan=False)]


class GroundRequest(Contract):
    """Ground one plan step's place word to a pixel of the observation image."""

    instruction: str = Field(min_length=1, max_length=2000, description="The task instruction.")
    step: PlanStep = Field(
        description="The step whose params['place'] is grounded, e.g. push(card, place='nearest table edge')."
    )
    observation: Observation = Field(
        description="The current observation: the colour image to point into, the scene description and the camera "
        "matrices (a depth image is not needed and may be left out)."
    )


class GroundResponse(Contract):
    """Where the step's place is: a positional description, a pixel on it and, when known, its world point."""

    place: str = Field(description="The place word that was grounded, as the step gave it.")
    region: str = Field(
        description="The region in words, e.g. 'the nearest table edge to the card (the +y edge), on the table top'."
    )
    pixel: tuple[PixelCoordinate, PixelCoordinate] = Field(
        description="Pixel (u, v) of the view's image on the region: u to the right, v down, pixel centres at "
        "integers (OpenCV); always inside the image."
    )
    view: ViewName = Field(
        default="scene",
        description="The image the pixel is in: 'scene' (the main camera, the default) or 'top' (the observation's "
        "top-down view, where the main view does not see the place).",
    )
    anchor: tuple[FiniteFloat, FiniteFloat, FiniteFloat] | None = Field(
        default=None,
        description="World point (metres) the backend projected to the pixel, when it reasoned in 3D (the offline "
        "backend); none for a VLM that only points into the image. The gateway uses the back-projected pixel.",
    )
    reasoning: str = Field(default="", max_length=20000, description="How the region was found.")
    backend: str = Field(description="Planner backend that answered.")
    model: str = Field(default="", description="Grounding model name, for VLM backends.")
    usage: ModelUsage | None = Field(default=None, description="Model cost of the answer (VLM backends).")
