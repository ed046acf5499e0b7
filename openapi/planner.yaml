components:
  schemas:
    AttemptRecord:
      additionalProperties: false
      description: What happened in one earlier attempt, as the planner sees it when replanning.
      properties:
        attempt:
          description: Attempt number, 0 for the first plan.
          minimum: 0.0
          title: Attempt
          type: integer
        error:
          anyOf:
          - $ref: '#/components/schemas/ErrorInfo'
          - type: 'null'
          description: The failure reported by the low-level module.
        failed_step:
          anyOf:
          - type: integer
          - type: 'null'
          description: Index of the step that failed.
          title: Failed Step
        plan:
          $ref: '#/components/schemas/PlanSkeleton'
          description: The plan that was tried.
        reflection:
          anyOf:
          - $ref: '#/components/schemas/Reflection'
          - type: 'null'
          description: The reflector's analysis.
      required:
      - attempt
      - plan
      title: AttemptRecord
      type: object
    CameraInfo:
      additionalProperties: false
      description: The camera an observation was taken with, in both conventions people use.
      properties:
        extrinsics:
          $ref: '#/components/schemas/Pose'
          description: Camera-to-world pose, OpenCV camera frame (x right, y down, z forward).
        intrinsics:
          $ref: '#/components/schemas/CameraIntrinsics'
        projection_matrix:
          description: OpenGL projection matrix, 16 floats column-major.
          items:
            type: number
          maxItems: 16
          minItems: 16
          title: Projection Matrix
          type: array
        view_matrix:
          description: OpenGL view matrix, 16 floats column-major (pybullet's layout).
          items:
            type: number
          maxItems: 16
          minItems: 16
          title: View Matrix
          type: array
      required:
      - intrinsics
      - extrinsics
      - view_matrix
      - projection_matrix
      title: CameraInfo
      type: object
    CameraIntrinsics:
      additionalProperties: false
      description: Pinhole intrinsics in pixels.
      properties:
        cx:
          default: 319.5
          description: Principal point x, px (the image centre by default).
          title: Cx
          type: number
        cy:
          default: 239.5
          description: Principal point y, px.
          title: Cy
          type: number
        far:
          default: 5.0
          description: Far clip, metres.
          exclusiveMinimum: 0.0
          title: Far
          type: number
        fx:
          default: 554.0
          description: 'Focal length x, px (554 at 640 px wide: a 60-degree horizontal field of view).'
          exclusiveMinimum: 0.0
          title: Fx
          type: number
        fy:
          default: 554.0
          description: Focal length y, px.
          exclusiveMinimum: 0.0
          title: Fy
          type: number
        height:
          default: 480
          description: Image height in pixels.
          exclusiveMinimum: 0.0
          maximum: 4096.0
          title: Height
          type: integer
        near:
          default: 0.05
          description: Near clip, metres.
          exclusiveMinimum: 0.0
          title: Near
          type: number
        width:
          default: 640
          description: Image width in pixels.
          exclusiveMinimum: 0.0
          maximum: 4096.0
          title: Width
          type: integer
      title: CameraIntrinsics
      type: object
    CandidateView:
      additionalProperties: false
      description: A sub-goal candidate as the selector sees it.
      properties:
        image:
          anyOf:
          - $ref: '#/components/schemas/EncodedImage'
          - type: 'null'
          description: Visual prompt of the candidate.
        index:
          description: Number drawn on the visual prompt.
          minimum: 0.0
          title: Index
          type: integer
        pose:
          $ref: '#/components/schemas/Pose'
          description: Candidate object pose.
        scores:
          additionalProperties:
            type: number
          description: 'The twin''s score terms of the candidate in [0, 1], higher is better (Candidate.scores: ik reachability,
            target, fixture, grasp, ...), shown to the selector.'
          title: Scores
          type: object
      required:
      - index
      - pose
      title: CandidateView
      type: object
    DepthImage:
      additionalProperties: false
      description: A depth image in metres along the camera's optical axis (z in the OpenCV camera frame).
      properties:
        data:
          description: Base64-encoded depth values in metres, row-major, height x width.
          title: Data
          type: string
        encoding:
          const: float32-le
          default: float32-le
          description: Row-major little-endian float32 values, base64-encoded.
          title: Encoding
          type: string
        height:
          description: Height in pixels.
          exclusiveMinimum: 0.0
          maximum: 4096.0
          title: Height
          type: integer
        width:
          description: Width in pixels.
          exclusiveMinimum: 0.0
          maximum: 4096.0
          title: Width
          type: integer
      required:
      - width
      - height
      - data
      title: DepthImage
      type: object
    EncodedImage:
      additionalProperties: false
      description: An RGB image carried inline as base64-encoded PNG.
      properties:
        data:
          description: Base64-encoded PNG bytes.
          title: Data
          type: string
        height:
          description: Height in pixels.
          exclusiveMinimum: 0.0
          maximum: 4096.0
          title: Height
          type: integer
        media_type:
          const: image/png
          default: image/png
          description: MIME type of the encoded data.
          title: Media Type
          type: string
        width:
          description: Width in pixels.
          exclusiveMinimum: 0.0
          maximum: 4096.0
          title: Width
          type: integer
      required:
      - width
      - height
      - data
      title: EncodedImage
      type: object
    ErrorCode:
      description: The closed set of failure codes any service reports. Each comes with a human message.
      enum:
      - ik_failure
      - collision
      - out_of_reach
      - no_grasp_found
      - slipped
      - push_stalled
      - object_fell
      - not_grasped
      - timeout
      - no_feasible_subgoal
      - target_not_met
      - invalid_plan
      - planner_error
      - invalid_answer
      - configuration_error
      - invalid_request
      - service_unavailable
      - internal_error
      - unauthorized
      - rate_limited
      title: ErrorCode
      type: string
    ErrorInfo:
      additionalProperties: false
      description: 'A failure as reported across a boundary: a code from the closed set and a message for people.'
      properties:
        code:
          $ref: '#/components/schemas/ErrorCode'
          description: Machine-readable failure code from the closed set.
        message:
          description: What went wrong and, where possible, what to do about it.
          title: Message
          type: string
      required:
      - code
      - message
      title: ErrorInfo
      type: object
    GroundRequest:
      additionalProperties: false
      description: Ground one plan step's place word to a pixel of the observation image.
      properties:
        instruction:
          description: The task instruction.
          maxLength: 2000
          minLength: 1
          title: Instruction
          type: string
        observation:
          $ref: '#/components/schemas/Observation'
          description: 'The current observation: the colour image to point into, the scene description and the camera matrices
            (a depth image is not needed and may be left out).'
        step:
          $ref: '#/components/schemas/PlanStep'
          description: The step whose params['place'] is grounded, e.g. push(card, place='nearest table edge').
      required:
      - instruction
      - step
      - observation
      title: GroundRequest
      type: object
    GroundResponse:
      additionalProperties: false
      description: 'Where the step''s place is: a positional description, a pixel on it and, when known, its world point.'
      properties:
        anchor:
          anyOf:
          - maxItems: 3
            minItems: 3
            prefixItems:
            - type: number
            - type: number
            - type: number
            type: array
          - type: 'null'
          description: World point (metres) the backend projected to the pixel, when it reasoned in 3D (the offline backend);
            none for a VLM that only points into the image. The gateway uses the back-projected pixel.
          title: Anchor
        backend:
          description: Planner backend that answered.
          title: Backend
          type: string
        model:
          default: ''
          description: Grounding model name, for VLM backends.
          title: Model
          type: string
        pixel:
          description: 'Pixel (u, v) of the view''s image on the region: u to the right, v down, pixel centres at integers
            (OpenCV); always inside the image.'
          maxItems: 2
          minItems: 2
          prefixItems:
          - maximum: 4096.0
            minimum: 0.0
            type: number
          - maximum: 4096.0
            minimum: 0.0
            type: number
          title: Pixel
          type: array
        place:
          description: The place word that was grounded, as the step gave it.
          title: Place
          type: string
        reasoning:
          default: ''
          description: How the region was found.
          maxLength: 20000
          title: Reasoning
          type: string
        region:
          description: The region in words, e.g. 'the nearest table edge to the card (the +y edge), on the table top'.
          title: Region
          type: string
        usage:
          anyOf:
          - $ref: '#/components/schemas/ModelUsage'
          - type: 'null'
          description: Model cost of the answer (VLM backends).
        view:
          default: scene
          description: 'The image the pixel is in: ''scene'' (the main camera, the default) or ''top'' (the observation''s
            top-down view, where the main view does not see the place).'
          enum:
          - scene
          - top
          title: View
          type: string
      required:
      - place
      - region
      - pixel
      - backend
      title: GroundResponse
      type: object
    Health:
      additionalProperties: false
      description: Liveness or readiness answer.
      properties:
        checks:
          additionalProperties:
            type: string
          description: Per-dependency result.
          title: Checks
          type: object
        elapsed_s:
          anyOf:
          - type: number
          - type: 'null'
          description: Time the checks took.
          title: Elapsed S
        status:
          description: '''ok'' when healthy or ready.'
          enum:
          - ok
          - unavailable
          title: Status
          type: string
      required:
      - status
      title: Health
      type: object
    HeldObject:
      additionalProperties: false
      description: 'What the gripper holds, and how: the grasp transform the grasp recorded.'
      properties:
        in_hand:
          $ref: '#/components/schemas/Pose'
          description: 'The object''s pose in the hand''s frame (the tool centre point between the fingertips, z along the
            fingers): the object''s world pose is the hand''s pose times this.'
        object:
          description: Name of the held object.
          title: Object
          type: string
      required:
      - object
      - in_hand
      title: HeldObject
      type: object
    ModelUsage:
      additionalProperties: false
      description: 'What a planner answer cost at the model: requests, tokens the server reported, images sent.'
      properties:
        completion_tokens:
          default: 0
          description: Completion tokens the server reported.
          minimum: 0.0
          title: Completion Tokens
          type: integer
        images:
          default: 0
          description: Images sent (counted per request).
          minimum: 0.0
          title: Images
          type: integer
        prompt_tokens:
          default: 0
          description: Prompt tokens the server reported.
          minimum: 0.0
          title: Prompt Tokens
          type: integer
        requests:
          default: 0
          description: HTTP requests to the model endpoint.
          minimum: 0.0
          title: Requests
          type: integer
      title: ModelUsage
      type: object
    ObjectDescription:
      additionalProperties: false
      description: 'One body as the scene description reports it: what a perception stack would say of it.'
      properties:
        name:
          description: Body name.
          title: Name
          type: string
        orientation:
          anyOf:
          - maxItems: 4
            minItems: 4
            prefixItems:
            - type: number
            - type: number
            - type: number
            - type: number
            type: array
          - type: 'null'
          description: 'Full orientation (x, y, z, w) in the world frame, when known: with size_m it is the body''s oriented
            bounding box (what a grounder needs to tell whether a camera sees past it).'
          title: Orientation
        position:
          description: Centre in the world frame, metres.
          maxItems: 3
          minItems: 3
          prefixItems:
          - type: number
          - type: number
          - type: number
          title: Position
          type: array
        role:
          description: '''object'' for movable bodies, ''fixture'' for static ones, ''table'' for the support.'
          title: Role
          type: string
        shape:
          description: Collision shape.
          title: Shape
          type: string
        size_m:
          description: Full extents along body axes, metres.
          maxItems: 3
          minItems: 3
          prefixItems:
          - type: number
          - type: number
          - type: number
          title: Size M
          type: array
        upright:
          description: Whether the body's z axis points up (within 10 degrees).
          title: Upright
          type: boolean
        yaw_deg:
          description: Heading of the body's x axis about world z, degrees.
          title: Yaw Deg
          type: number
      required:
      - name
      - role
      - shape
      - size_m
      - position
      - yaw_deg
      - upright
      title: ObjectDescription
      type: object
    Observation:
      additionalProperties: false
      description: 'One observation of the execution environment: the main view, optionally a top-down one, and the state.'
      properties:
        camera:
          $ref: '#/components/schemas/CameraInfo'
          description: Camera matrices for back-projection.
        depth:
          anyOf:
          - $ref: '#/components/schemas/DepthImage'
          - type: 'null'
          description: Depth image aligned with the colour image.
        description:
          $ref: '#/components/schemas/SceneDescription'
          description: Structured scene description.
        held:
          anyOf:
          - $ref: '#/components/schemas/HeldObject'
          - type: 'null'
          description: The object in the gripper and its grasp transform; none when the hand is empty.
        object_poses:
          additionalProperties:
            $ref: '#/components/schemas/Pose'
          description: Current pose of every movable object.
          title: Object Poses
          type: object
        rgb:
          $ref: '#/components/schemas/EncodedImage'
          description: Colour image from the observation camera (the 'scene' view).
        sim_time_s:
          default: 0.0
          description: Simulated time since the episode started, seconds.
          title: Sim Time S
          type: number
        top:
          anyOf:
          - $ref: '#/components/schemas/ObservationView'
          - type: 'null'
          description: 'The ''top'' view: the same moment from the scene''s top camera straight down, when it has one.'
      required:
      - rgb
      - camera
      - object_poses
      - description
      title: Observation
      type: object
    ObservationView:
      additionalProperties: false
      description: 'A second view of the same moment: another camera''s colour image, its depth and its matrices.'
      properties:
        camera:
          $ref: '#/components/schemas/CameraInfo'
          description: Camera matrices for back-projection.
        depth:
          anyOf:
          - $ref: '#/components/schemas/DepthImage'
          - type: 'null'
          description: Depth image aligned with the colour image.
        rgb:
          $ref: '#/components/schemas/EncodedImage'
          description: Colour image from this view's camera.
      required:
      - rgb
      - camera
      title: ObservationView
      type: object
    PlanRequest:
      additionalProperties: false
      description: Ask for a plan skeleton.
      properties:
        history:
          description: Earlier attempts, oldest first.
          items:
            $ref: '#/components/schemas/AttemptRecord'
          maxItems: 16
          title: History
          type: array
        instruction:
          description: The task instruction.
          maxLength: 2000
          minLength: 1
          title: Instruction
          type: string
        observation:
          $ref: '#/components/schemas/Observation'
          description: The current observation.
        seed:
          default: 0
          description: Seed for any sampling the backend does.
          title: Seed
          type: integer
      required:
      - instruction
      - observation
      title: PlanRequest
      type: object
    PlanResponse:
      additionalProperties: false
      description: A plan skeleton and who made it.
      properties:
        backend:
          description: Planner backend that answered.
          title: Backend
          type: string
        model:
          default: ''
          description: Model name, for VLM backends.
          title: Model
          type: string
        plan:
          $ref: '#/components/schemas/PlanSkeleton'
          description: The plan skeleton.
        usage:
          anyOf:
          - $ref: '#/components/schemas/ModelUsage'
          - type: 'null'
          description: Model cost of the answer (VLM backends).
      required:
      - plan
      - backend
      title: PlanResponse
      type: object
    PlanSkeleton:
      additionalProperties: false
      description: A sequence of primitives with discrete parameters, and the reasoning that led to it.
      properties:
        reasoning:
          default: ''
          description: Chain of thought recorded with the plan.
          maxLength: 20000
          title: Reasoning
          type: string
        steps:
          description: Primitives in execution order.
          items:
            $ref: '#/components/schemas/PlanStep'
          maxItems: 12
          minItems: 1
          title: Steps
          type: array
      required:
      - steps
      title: PlanSkeleton
      type: object
    PlanStep:
      additionalProperties: false
      description: One primitive with its discrete parameters, e.g. ``push(box, place="target")``.
      properties:
        object:
          anyOf:
          - type: string
          - type: 'null'
          description: Name of the object acted on (none for release).
          title: Object
        params:
          additionalProperties:
            anyOf:
            - type: string
            - type: number
            - type: integer
            - type: boolean
          description: 'Discrete parameters, e.g. {''place'': ''target''} or {''place'': ''nearest table edge''}.'
          title: Params
          type: object
        primitive:
          $ref: '#/components/schemas/Primitive'
          description: The action primitive.
      required:
      - primitive
      title: PlanStep
      type: object
    Pose:
      additionalProperties: false
      description: 'A rigid pose in the world frame: position in metres, orientation as a unit quaternion (x, y, z, w).


        A non-unit quaternion is normalised on input; a zero or non-finite one is rejected.'
      properties:
        orientation:
          default:
          - 0.0
          - 0.0
          - 0.0
          - 1.0
          description: Orientation as a unit quaternion (x, y, z, w); normalised on input, zero rejected.
          maxItems: 4
          minItems: 4
          prefixItems:
          - type: number
          - type: number
          - type: number
          - type: number
          title: Orientation
          type: array
        position:
          description: Position (x, y, z) in metres in the world frame.
          maxItems: 3
          minItems: 3
          prefixItems:
          - type: number
          - type: number
          - type: number
          title: Position
          type: array
      required:
      - position
      title: Pose
      type: object
    Primitive:
      description: 'Action primitives: non-prehensile (push, rotate) and prehensile (grasp, moveto, release).'
      enum:
      - push
      - rotate
      - grasp
      - moveto
      - release
      - poke
      title: Primitive
      type: string
    Problem:
      additionalProperties: false
      description: Body of every 4xx/5xx answer of every service.
      properties:
        code:
          $ref: '#/components/schemas/ErrorCode'
          default: invalid_request
          description: Failure code from the closed set.
        detail:
          description: What was wrong with the request and what to do about it.
          title: Detail
          type: string
        errors:
          description: Field-level validation errors, when the body failed validation.
          items:
            additionalProperties: true
            type: object
          title: Errors
          type: array
      required:
      - detail
      title: Problem
      type: object
    ReflectRequest:
      additionalProperties: false
      description: Ask the reflector why a step failed.
      properties:
        error:
          $ref: '#/components/schemas/ErrorInfo'
          description: The low-level failure.
        failed_step:
          description: Index of the failed step.
          minimum: 0.0
          title: Failed Step
          type: integer
        history:
          description: Earlier attempts.
          items:
            $ref: '#/components/schemas/AttemptRecord'
          maxItems: 16
          title: History
          type: array
        instruction:
          description: The task instruction.
          maxLength: 2000
          minLength: 1
          title: Instruction
          type: string
        observation:
          $ref: '#/components/schemas/Observation'
          description: The observation after the failure.
        plan:
          $ref: '#/components/schemas/PlanSkeleton'
          description: The plan that failed.
      required:
      - instruction
      - plan
      - failed_step
      - error
      - observation
      title: ReflectRequest
      type: object
    ReflectResponse:
      additionalProperties: false
      description: The reflector's answer.
      properties:
        backend:
          description: Planner backend that answered.
          title: Backend
          type: string
        reflection:
          $ref: '#/components/schemas/Reflection'
          description: Cause and advice.
        usage:
          anyOf:
          - $ref: '#/components/schemas/ModelUsage'
          - type: 'null'
          description: Model cost of the answer (VLM backends).
      required:
      - reflection
      - backend
      title: ReflectResponse
      type: object
    Reflection:
      additionalProperties: false
      description: The reflector's explanation of a failure and its advice for the replan.
      properties:
        advice:
          description: What the next plan should do differently.
          title: Advice
          type: string
        cause:
          description: The likely root cause of the failure.
          title: Cause
          type: string
      required:
      - cause
      - advice
      title: Reflection
      type: object
    SceneDescription:
      additionalProperties: false
      description: A short structured description of the scene, plus the same as a sentence for a VLM prompt.
      properties:
        bodies:
          description: Every table, fixture and object in view.
          items:
            $ref: '#/components/schemas/ObjectDescription'
          title: Bodies
          type: array
        gripper_max_aperture_m:
          description: Widest opening of the gripper, metres.
          title: Gripper Max Aperture M
          type: number
        scene_name:
          default: ''
          description: Name of the scene spec, e.g. 'box-3' for seed 3 of the Box benchmark task.
          title: Scene Name
          type: string
        table_bounds:
          description: Table top extent (x_min, x_max, y_min, y_max), metres.
          maxItems: 4
          minItems: 4
          prefixItems:
          - type: number
          - type: number
          - type: number
          - type: number
          title: Table Bounds
          type: array
        table_top_z:
          description: World z of the support surface, metres.
          title: Table Top Z
          type: number
        target_object:
          description: The object the instruction is about.
          title: Target Object
          type: string
        target_pose:
          anyOf:
          - $ref: '#/components/schemas/Pose'
          - type: 'null'
          description: The object's target pose, when the goal is a pose.
        target_region_center:
          anyOf:
          - maxItems: 3
            minItems: 3
            prefixItems:
            - type: number
            - type: number
            - type: number
            type: array
          - type: 'null'
          description: Centre of the target region, when the goal is a region.
          title: Target Region Center
        text:
          description: One paragraph describing the scene in words.
          title: Text
          type: string
      required:
      - text
      - bodies
      - table_top_z
      - table_bounds
      - target_object
      - gripper_max_aperture_m
      title: SceneDescription
      type: object
    SelectRequest:
      additionalProperties: false
      description: Ask the selector to pick one of the rendered sub-goal candidates.
      properties:
        candidates:
          description: Rendered candidates.
          items:
            $ref: '#/components/schemas/CandidateView'
          maxItems: 16
          minItems: 1
          title: Candidates
          type: array
        description:
          $ref: '#/components/schemas/SceneDescription'
          description: The current scene description.
        instruction:
          description: The task instruction.
          maxLength: 2000
          minLength: 1
          title: Instruction
          type: string
        next_step:
          anyOf:
          - $ref: '#/components/schemas/PlanStep'
          - type: 'null'
          description: The step after it, if any.
        step:
          $ref: '#/components/schemas/PlanStep'
          description: The current step.
      required:
      - instruction
      - step
      - candidates
      - description
      title: SelectRequest
      type: object
    SelectResponse:
      additionalProperties: false
      description: The selector's choice.
      properties:
        backend:
          description: Planner backend that answered.
          title: Backend
          type: string
        index:
          description: Index of the chosen candidate.
          minimum: 0.0
          title: Index
          type: integer
        reasoning:
          default: ''
          description: Why this candidate.
          title: Reasoning
          type: string
        usage:
          anyOf:
          - $ref: '#/components/schemas/ModelUsage'
          - type: 'null'
          description: Model cost of the answer (VLM backends).
      required:
      - index
      - backend
      title: SelectResponse
      type: object
  securitySchemes:
    InternalToken:
      description: The stack's service-to-service token (ADAPTPNP_INTERNAL_TOKEN), required when it is set.
      scheme: bearer
      type: http
info:
  description: "Task planner, reflector and sub-goal selector of AdaptPNP.\n\n- `POST /v1/plan`: a plan skeleton (primitives\
    \ push, rotate, grasp, moveto, release with discrete parameters)\n  for an instruction, an observation and the earlier\
    \ attempts.\n- `POST /v1/reflect`: why a step failed, and advice for the replan.\n- `POST /v1/select`: which rendered\
    \ sub-goal candidate to execute; `index` is always one of the candidates'\n  numbers.\n- `POST /v1/ground`: region reasoning\
    \ and 2D grounding of a step's place word (`params[\"place\"]`: \"target\",\n  \"nearest table edge\", \"toward target\"\
    , \"nearest fixture\" or a fixture's name): the region in words and a pixel\n  (u, v) of the observation image on it,\
    \ always inside the image; an unknown place word is a 422 naming the\n  known ones.\n\nBackends: `offline` (deterministic\
    \ rules, no network) and `openai` (any OpenAI-compatible chat-completions\nendpoint; docs/vlm.md). Errors are `Problem`\
    \ bodies; a backend failure is a 502 with code `invalid_answer`,\n`configuration_error`, `service_unavailable` or `planner_error`.\n"
  title: AdaptPNP planner
  version: 0.1.0
openapi: 3.1.0
paths:
  /healthz:
    get:
      description: 'Liveness: the process answers.'
      operationId: healthz
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Health'
          description: Successful Response
        '400':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request could not be processed as sent.
        '404':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: No such resource.
        '413':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is larger than the service accepts.
        '422':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body or parameters failed validation; `errors` says where.
        '500':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: An internal error; the message says what failed.
      summary: Healthz
      tags:
      - health
  /readyz:
    get:
      description: 'Readiness: the backend is configured (the VLM endpoint is not called).'
      operationId: readyz
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Health'
          description: Successful Response
        '400':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request could not be processed as sent.
        '404':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: No such resource.
        '413':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is larger than the service accepts.
        '422':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body or parameters failed validation; `errors` says where.
        '500':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: An internal error; the message says what failed.
      summary: Readyz
      tags:
      - health
  /v1/ground:
    post:
      description: Describe the region the step's place word means and give a pixel of the observation image on it.
      operationId: ground
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/GroundRequest'
        required: true
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/GroundResponse'
          description: Successful Response
        '400':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request could not be processed as sent.
        '401': &id001
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'No valid credentials: the `Authorization: Bearer` header is missing or wrong (header `WWW-Authenticate`
            says which scheme).'
        '404':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: No such resource.
        '413':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is larger than the service accepts.
        '422':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body or parameters failed validation; `errors` says where.
        '500':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: An internal error; the message says what failed.
        '502':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'The planner backend could not answer: the VLM''s answer was still invalid after a re-ask (invalid_answer,
            reflectable), the endpoint is misconfigured (configuration_error: key, model or URL), failed or timed out (service_unavailable),
            or rejected the request (planner_error); the detail says what was wrong and which setting to fix.'
      security:
      - InternalToken: []
      summary: Ground
      tags:
      - planner
  /v1/plan:
    post:
      description: Generate a plan skeleton for the instruction from the observation and the earlier attempts.
      operationId: plan
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/PlanRequest'
        required: true
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/PlanResponse'
          description: Successful Response
        '400':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request could not be processed as sent.
        '401': *id001
        '404':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: No such resource.
        '413':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is larger than the service accepts.
        '422':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body or parameters failed validation; `errors` says where.
        '500':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: An internal error; the message says what failed.
        '502':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'The planner backend could not answer: the VLM''s answer was still invalid after a re-ask (invalid_answer,
            reflectable), the endpoint is misconfigured (configuration_error: key, model or URL), failed or timed out (service_unavailable),
            or rejected the request (planner_error); the detail says what was wrong and which setting to fix.'
      security:
      - InternalToken: []
      summary: Plan
      tags:
      - planner
  /v1/reflect:
    post:
      description: Explain why a plan step failed and advise the next plan.
      operationId: reflect
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/ReflectRequest'
        required: true
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ReflectResponse'
          description: Successful Response
        '400':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request could not be processed as sent.
        '401': *id001
        '404':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: No such resource.
        '413':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is larger than the service accepts.
        '422':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body or parameters failed validation; `errors` says where.
        '500':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: An internal error; the message says what failed.
        '502':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'The planner backend could not answer: the VLM''s answer was still invalid after a re-ask (invalid_answer,
            reflectable), the endpoint is misconfigured (configuration_error: key, model or URL), failed or timed out (service_unavailable),
            or rejected the request (planner_error); the detail says what was wrong and which setting to fix.'
      security:
      - InternalToken: []
      summary: Reflect
      tags:
      - planner
  /v1/select:
    post:
      description: Choose one of the rendered sub-goal candidates of the current step.
      operationId: select
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/SelectRequest'
        required: true
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/SelectResponse'
          description: Successful Response
        '400':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The request could not be processed as sent.
        '401': *id001
        '404':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: No such resource.
        '413':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body is larger than the service accepts.
        '422':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The body or parameters failed validation; `errors` says where.
        '500':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: An internal error; the message says what failed.
        '502':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: 'The planner backend could not answer: the VLM''s answer was still invalid after a re-ask (invalid_answer,
            reflectable), the endpoint is misconfigured (configuration_error: key, model or URL), failed or timed out (service_unavailable),
            or rejected the request (planner_error); the detail says what was wrong and which setting to fix.'
      security:
      - InternalToken: []
      summary: Select
      tags:
      - planner
