"""Wire contracts of every service boundary (pydantic v2, no FastAPI, Celery or pybullet)."""

from adaptpnp.contracts.common import DepthImage, EncodedImage, ErrorCode, ErrorInfo, Pose, Problem
from adaptpnp.contracts.execution import EpisodeCreate, EpisodeInfo, ExecutionFeedback, StepRequest
from adaptpnp.contracts.jobs import (
    BenchmarkInfo,
    BenchmarkList,
    BenchmarkScene,
    CustomScene,
    Event,
    Health,
    Job,
    JobKind,
    JobList,
    Status,
    Task,
    TaskAccepted,
    TaskCreate,
    TaskOptions,
    TaskResult,
)
from adaptpnp.contracts.observation import CameraInfo, ObjectDescription, Observation, SceneDescription
from adaptpnp.contracts.plan import (
    AttemptRecord,
    CandidateView,
    InvalidPlanError,
    PlanRequest,
    PlanResponse,
    PlanSkeleton,
    PlanStep,
    Primitive,
    ReflectRequest,
    ReflectResponse,
    Reflection,
    SelectRequest,
    SelectResponse,
    check_plan,
)
from adaptpnp.contracts.scene import (
    CameraIntrinsics,
    CameraSpec,
    FixtureSpec,
    ObjectSpec,
    Region,
    RobotSpec,
    SceneSpec,
    Shape,
    TableSpec,
    TargetSpec,
    Tolerances,
)
from adaptpnp.contracts.twin import Candidate, SampleRequest, SampleResult

__all__ = [name for name in dir() if not name.startswith("_")]
