components:
  schemas:
    BenchmarkInfo:
      additionalProperties: false
      description: A benchmark task the gateway can reset.
      properties:
        description:
          description: What the task is.
          title: Description
          type: string
        instruction:
          description: A default instruction for it.
          title: Instruction
          type: string
        kind:
          description: Task family.
          title: Kind
          type: string
        name:
          description: Task name, as given in scene.benchmark.
          title: Name
          type: string
      required:
      - name
      - kind
      - description
      - instruction
      title: BenchmarkInfo
      type: object
    BenchmarkList:
      additionalProperties: false
      description: All benchmark tasks.
      properties:
        benchmarks:
          description: Registered tasks.
          items:
            $ref: '#/components/schemas/BenchmarkInfo'
          title: Benchmarks
          type: array
      required:
      - benchmarks
      title: BenchmarkList
      type: object
    BenchmarkScene:
      additionalProperties: false
      description: A benchmark task's scene, reset with a seed.
      properties:
        benchmark:
          description: Benchmark task name, see GET /v1/benchmarks.
          title: Benchmark
          type: string
        seed:
          default: 0
          description: Seed of the task's reset (an integer, not a string or boolean).
          maximum: 2147483647.0
          minimum: 0.0
          title: Seed
          type: integer
      required:
      - benchmark
      title: BenchmarkScene
      type: object
    BoxPart:
      additionalProperties: false
      description: One box of a compound rigid body (e.g. the shaft or the blade of an L-shaped hook), in the body frame.
      properties:
        pose:
          $ref: '#/components/schemas/Pose'
          description: Pose of the box's centre in the body frame (not the world frame).
        size:
          description: Full extents of the box along its own x, y, z axes, metres.
          maxItems: 3
          minItems: 3
          prefixItems:
          - exclusiveMinimum: 0.0
            maximum: 5.0
            type: number
          - exclusiveMinimum: 0.0
            maximum: 5.0
            type: number
          - exclusiveMinimum: 0.0
            maximum: 5.0
            type: number
          title: Size
          type: array
      required:
      - size
      title: BoxPart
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
    CameraSpec:
      additionalProperties: false
      description: 'The observation camera: intrinsics and extrinsics.


        The extrinsics are the camera-to-world pose in the OpenCV convention: camera x right,

        y down, z along the optical axis.'
      properties:
        extrinsics:
          $ref: '#/components/schemas/Pose'
          description: 'Camera-to-world pose (OpenCV camera frame: x right, y down, z forward).'
        intrinsics:
          $ref: '#/components/schemas/CameraIntrinsics'
          description: Pinhole intrinsics.
      required:
      - extrinsics
      title: CameraSpec
      type: object
    CustomScene:
      additionalProperties: false
      description: A user's own scene.
      properties:
        spec:
          $ref: '#/components/schemas/SceneSpec'
          description: The full scene specification. Plain boxes described with their body axes in another order than the
            benchmark's are relabelled (docs/scenes.md, 'Body axes'); a mesh standing on the table must be in one of its stable
            resting poses (docs/scenes.md, 'Meshes').
      required:
      - spec
      title: CustomScene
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
    FixtureSpec:
      additionalProperties: false
      description: 'A static body (wall, shelf, ramp, ...): never moves, infinite mass.'
      properties:
        color:
          default:
          - 0.6
          - 0.6
          - 0.6
          - 1.0
          description: RGBA colour in [0, 1].
          maxItems: 4
          minItems: 4
          prefixItems:
          - maximum: 1.0
            minimum: 0.0
            type: number
          - maximum: 1.0
            minimum: 0.0
            type: number
          - maximum: 1.0
            minimum: 0.0
            type: number
          - maximum: 1.0
            minimum: 0.0
            type: number
          title: Color
          type: array
        friction:
          default: 0.5
          description: Lateral friction coefficient.
          maximum: 5.0
          minimum: 0.0
          title: Friction
          type: number
        mesh:
          anyOf:
          - $ref: '#/components/schemas/MeshSpec'
          - type: 'null'
          description: 'With shape ''mesh'': the mesh (its contact shape is its V-HACD convex decomposition); ''size'' must
            be its scaled bounding box (the error says the right one).'
        name:
          description: Unique name, lower-case snake_case.
          pattern: ^[a-z][a-z0-9_]{0,31}$
          title: Name
          type: string
        parts:
          anyOf:
          - items:
              $ref: '#/components/schemas/BoxPart'
            maxItems: 8
            minItems: 1
            type: array
          - type: 'null'
          description: 'Boxes making up a compound rigid body (e.g. an L-shaped hook), posed in the body frame; ''shape''
            must then be ''box'' and ''size'' the parts'' bounding box, which must be centred on the body origin (so every
            bounding-box check sees the compound''s extent). None: a single box or cylinder.'
          title: Parts
        pose:
          $ref: '#/components/schemas/Pose'
          description: Pose of the body's centre in the world frame.
        restitution:
          default: 0.0
          description: 'Bounciness in [0, 1]; a contact bounces with the product of the two bodies'' values (set the table''s
            too for an object to bounce on it). 0: impacts are plastic, as in every benchmark scene.'
          maximum: 1.0
          minimum: 0.0
          title: Restitution
          type: number
        rolling_friction:
          default: 0.0
          description: 'Rolling resistance, metres (pybullet''s rollingFriction, combined like spinning friction): what stops
            a cylinder or a rounded mesh rolling on; 0 rolls freely.'
          maximum: 0.1
          minimum: 0.0
          title: Rolling Friction
          type: number
        shape:
          $ref: '#/components/schemas/Shape'
          default: box
          description: Collision shape.
        size:
          description: 'Full extents along the body''s x, y, z axes, metres (a cylinder: diameter, diameter, height).'
          maxItems: 3
          minItems: 3
          prefixItems:
          - exclusiveMinimum: 0.0
            maximum: 5.0
            type: number
          - exclusiveMinimum: 0.0
            maximum: 5.0
            type: number
          - exclusiveMinimum: 0.0
            maximum: 5.0
            type: number
          title: Size
          type: array
        spinning_friction:
          default: 0.0
          description: Torsional friction about the contact normal, metres (pybullet's spinningFriction; a contact takes this
            body's value times the other's lateral friction, plus the other way round).
          maximum: 0.1
          minimum: 0.0
          title: Spinning Friction
          type: number
      required:
      - name
      - size
      - pose
      title: FixtureSpec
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
    Job:
      additionalProperties: false
      description: One unit of queued work of a task's episode loop.
      properties:
        attempt:
          description: 'Attempt number: 0 for the first plan, n for the n-th replan.'
          title: Attempt
          type: integer
        created_at:
          description: When it was enqueued (UTC).
          format: date-time
          title: Created At
          type: string
        error:
          anyOf:
          - $ref: '#/components/schemas/ErrorInfo'
          - type: 'null'
          description: Why it failed.
        finished_at:
          anyOf:
          - format: date-time
            type: string
          - type: 'null'
          description: When it finished (UTC).
          title: Finished At
        id:
          description: Job id (also the queue message id).
          title: Id
          type: string
        kind:
          $ref: '#/components/schemas/JobKind'
          description: What the job does.
        parent_id:
          anyOf:
          - type: string
          - type: 'null'
          description: The job that enqueued this one.
          title: Parent Id
        runs:
          default: 0
          description: How many times a worker started it (more than 1 after a redelivery).
          title: Runs
          type: integer
        started_at:
          anyOf:
          - format: date-time
            type: string
          - type: 'null'
          description: When a worker started it (UTC).
          title: Started At
        status:
          $ref: '#/components/schemas/Status'
          description: Lifecycle state.
        step_index:
          anyOf:
          - type: integer
          - type: 'null'
          description: Plan step the job works on (sample, select, execute).
          title: Step Index
        summary:
          additionalProperties: true
          description: Short result, e.g. the plan or the chosen pose.
          title: Summary
          type: object
        task_id:
          description: The task it belongs to.
          title: Task Id
          type: string
      required:
      - id
      - task_id
      - kind
      - attempt
      - status
      - created_at
      title: Job
      type: object
    JobKind:
      description: What a job does in the episode loop.
      enum:
      - plan
      - sample
      - select
      - execute
      - reflect
      title: JobKind
      type: string
    JobList:
      additionalProperties: false
      description: Jobs of a task, in creation order.
      properties:
        jobs:
          description: Jobs, oldest first.
          items:
            $ref: '#/components/schemas/Job'
          title: Jobs
          type: array
      required:
      - jobs
      title: JobList
      type: object
    MeshSpec:
      additionalProperties: false
      description: 'A triangle mesh: a named asset that ships with pybullet_data (``GET``-able list: ``adaptpnp.assets``),
        or

        inline vertices and faces. The body frame is the mesh''s bounding-box centre (the mesh is shifted so).'
      properties:
        asset:
          anyOf:
          - pattern: ^[A-Za-z0-9_.-]{1,64}$
            type: string
          - type: 'null'
          description: 'A named asset (''duck'', ''bunny'', ''teddy'', ''stone'': object-sized and upright) or an OBJ/STL
            file name in pybullet_data (its own units and axes).'
          title: Asset
        data:
          anyOf:
          - maxLength: 4000000
            type: string
          - type: 'null'
          description: Inline mesh file (OBJ, STL or GLB; see 'format' and 'encoding'), read with trimesh when the spec is
            validated and replaced by its 'vertices' and 'faces' (the stored spec carries those). A GLB's geometry is merged
            with its node transforms applied; glTF is y-up, so pose the body accordingly.
          title: Data
        encoding:
          default: base64
          description: 'How ''data'' is encoded: base64 (any format), or text (OBJ, ASCII STL).'
          enum:
          - base64
          - text
          title: Encoding
          type: string
        faces:
          anyOf:
          - items:
              maxItems: 3
              minItems: 3
              prefixItems:
              - type: integer
              - type: integer
              - type: integer
              type: array
            maxItems: 10000
            type: array
          - type: 'null'
          description: 'Inline mesh: triangles as indices into ''vertices''.'
          title: Faces
        format:
          anyOf:
          - enum:
            - obj
            - stl
            - glb
            type: string
          - type: 'null'
          description: File format of 'data' (required with it).
          title: Format
        scale:
          default: 1.0
          description: Uniform scale applied to the mesh (after a named asset's own).
          exclusiveMinimum: 0.0
          maximum: 100.0
          title: Scale
          type: number
        vertices:
          anyOf:
          - items:
              maxItems: 3
              minItems: 3
              prefixItems:
              - type: number
              - type: number
              - type: number
              type: array
            maxItems: 5000
            type: array
          - type: 'null'
          description: 'Inline mesh: vertex positions in the mesh''s units.'
          title: Vertices
      title: MeshSpec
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
    MovedObject:
      additionalProperties: false
      description: A movable object other than the target that the episode moved (a side effect).
      properties:
        distance_m:
          description: Distance its centre moved from its start, metres.
          title: Distance M
          type: number
        name:
          description: Name of the object.
          title: Name
          type: string
        rotation_deg:
          description: Angle it turned from its start, degrees (symmetry-aware).
          title: Rotation Deg
          type: number
      required:
      - name
      - distance_m
      - rotation_deg
      title: MovedObject
      type: object
    ObjectSpec:
      additionalProperties: false
      description: A movable object.
      properties:
        color:
          default:
          - 0.6
          - 0.6
          - 0.6
          - 1.0
          description: RGBA colour in [0, 1].
          maxItems: 4
          minItems: 4
          prefixItems:
          - maximum: 1.0
            minimum: 0.0
            type: number
          - maximum: 1.0
            minimum: 0.0
            type: number
          - maximum: 1.0
            minimum: 0.0
            type: number
          - maximum: 1.0
            minimum: 0.0
            type: number
          title: Color
          type: array
        friction:
          default: 0.5
          description: Lateral friction coefficient.
          maximum: 5.0
          minimum: 0.0
          title: Friction
          type: number
        mass:
          description: Mass in kilograms.
          exclusiveMinimum: 0.0
          maximum: 50.0
          title: Mass
          type: number
        mesh:
          anyOf:
          - $ref: '#/components/schemas/MeshSpec'
          - type: 'null'
          description: 'With shape ''mesh'': the mesh (its contact shape is its V-HACD convex decomposition); ''size'' must
            be its scaled bounding box (the error says the right one).'
        name:
          description: Unique name, lower-case snake_case.
          pattern: ^[a-z][a-z0-9_]{0,31}$
          title: Name
          type: string
        parts:
          anyOf:
          - items:
              $ref: '#/components/schemas/BoxPart'
            maxItems: 8
            minItems: 1
            type: array
          - type: 'null'
          description: 'Boxes making up a compound rigid body (e.g. an L-shaped hook), posed in the body frame; ''shape''
            must then be ''box'' and ''size'' the parts'' bounding box, which must be centred on the body origin (so every
            bounding-box check sees the compound''s extent). None: a single box or cylinder.'
          title: Parts
        pose:
          $ref: '#/components/schemas/Pose'
          description: Pose of the body's centre in the world frame.
        restitution:
          default: 0.0
          description: 'Bounciness in [0, 1]; a contact bounces with the product of the two bodies'' values (set the table''s
            too for an object to bounce on it). 0: impacts are plastic, as in every benchmark scene.'
          maximum: 1.0
          minimum: 0.0
          title: Restitution
          type: number
        rolling_friction:
          default: 0.0
          description: 'Rolling resistance, metres (pybullet''s rollingFriction, combined like spinning friction): what stops
            a cylinder or a rounded mesh rolling on; 0 rolls freely.'
          maximum: 0.1
          minimum: 0.0
          title: Rolling Friction
          type: number
        shape:
          $ref: '#/components/schemas/Shape'
          default: box
          description: Collision shape.
        size:
          description: 'Full extents along the body''s x, y, z axes, metres (a cylinder: diameter, diameter, height).'
          maxItems: 3
          minItems: 3
          prefixItems:
          - exclusiveMinimum: 0.0
            maximum: 5.0
            type: number
          - exclusiveMinimum: 0.0
            maximum: 5.0
            type: number
          - exclusiveMinimum: 0.0
            maximum: 5.0
            type: number
          title: Size
          type: array
        spinning_friction:
          default: 0.0
          description: Torsional friction about the contact normal, metres (pybullet's spinningFriction; a contact takes this
            body's value times the other's lateral friction, plus the other way round).
          maximum: 0.1
          minimum: 0.0
          title: Spinning Friction
          type: number
      required:
      - name
      - size
      - pose
      - mass
      title: ObjectSpec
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
    Region:
      additionalProperties: false
      description: An axis-aligned box region in the world frame.
      properties:
        center:
          description: Centre (x, y, z), metres.
          maxItems: 3
          minItems: 3
          prefixItems:
          - type: number
          - type: number
          - type: number
          title: Center
          type: array
        half_extents:
          description: Half extents along world x, y, z, metres.
          maxItems: 3
          minItems: 3
          prefixItems:
          - exclusiveMinimum: 0.0
            maximum: 5.0
            type: number
          - exclusiveMinimum: 0.0
            maximum: 5.0
            type: number
          - exclusiveMinimum: 0.0
            maximum: 5.0
            type: number
          title: Half Extents
          type: array
      required:
      - center
      - half_extents
      title: Region
      type: object
    RobotModel:
      description: Arms the executor knows (URDFs from ``pybullet_data``).
      enum:
      - panda
      title: RobotModel
      type: string
    RobotSpec:
      additionalProperties: false
      description: The arm and where its base stands.
      properties:
        base_pose:
          $ref: '#/components/schemas/Pose'
          description: Pose of the arm's base link in the world frame.
        model:
          $ref: '#/components/schemas/RobotModel'
          default: panda
          description: Arm model.
      title: RobotSpec
      type: object
    SceneSpec:
      additionalProperties: false
      description: 'A complete scene: arm, table, static fixtures, movable objects, camera and target.'
      properties:
        camera:
          $ref: '#/components/schemas/CameraSpec'
          description: 'The observation camera: the image planners see, grounding pixels are picked in and depth is back-projected
            from, and the view the twin renders its candidates from. The benchmark tasks look at the workspace from the side
            opposite the arm at an angle (adaptpnp.camera.oblique_camera).'
        fixtures:
          description: Static bodies.
          items:
            $ref: '#/components/schemas/FixtureSpec'
          maxItems: 32
          title: Fixtures
          type: array
        kind:
          default: custom
          description: Task family, as in the paper's Table I.
          enum:
          - alignment
          - extrinsic_dexterity
          - tool_use
          - custom
          title: Kind
          type: string
        name:
          default: custom
          description: Human name of the scene.
          maxLength: 64
          title: Name
          type: string
        objects:
          description: Movable objects.
          items:
            $ref: '#/components/schemas/ObjectSpec'
          maxItems: 16
          minItems: 1
          title: Objects
          type: array
        robot:
          $ref: '#/components/schemas/RobotSpec'
          description: The arm.
        table:
          $ref: '#/components/schemas/TableSpec'
          description: The support table.
        target:
          $ref: '#/components/schemas/TargetSpec'
          description: The goal.
        top_camera:
          anyOf:
          - $ref: '#/components/schemas/CameraSpec'
          - type: 'null'
          description: 'An optional second camera, straight down over the table: its image is sent beside the main one, and
            a grounding pixel may be picked in it where the main view does not see a place (behind a fixture). None: one view
            only.'
      required:
      - objects
      - camera
      - target
      title: SceneSpec
      type: object
    Shape:
      description: 'Collision shapes: primitives, or a mesh (``BodySpec.mesh``).'
      enum:
      - box
      - cylinder
      - mesh
      title: Shape
      type: string
    Status:
      description: Our own lifecycle states, for tasks and jobs alike (never Celery's).
      enum:
      - queued
      - running
      - succeeded
      - failed
      - cancelled
      title: Status
      type: string
    TableSpec:
      additionalProperties: false
      description: A rectangular table whose top surface is the support plane of the scene.
      properties:
        center:
          default:
          - 0.5
          - 0.0
          description: World (x, y) of the table top's centre, metres.
          maxItems: 2
          minItems: 2
          prefixItems:
          - type: number
          - type: number
          title: Center
          type: array
        friction:
          default: 0.5
          description: Lateral friction coefficient (pybullet multiplies the two bodies' values).
          maximum: 5.0
          minimum: 0.0
          title: Friction
          type: number
        height:
          default: 0.0
          description: World z of the table top, metres.
          maximum: 2.0
          minimum: 0.0
          title: Height
          type: number
        restitution:
          default: 0.0
          description: Bounciness in [0, 1] (a contact bounces with the product of both bodies' values).
          maximum: 1.0
          minimum: 0.0
          title: Restitution
          type: number
        rolling_friction:
          default: 0.0
          description: 'Rolling resistance, metres (pybullet''s rollingFriction; 0: a ball rolls freely).'
          maximum: 0.1
          minimum: 0.0
          title: Rolling Friction
          type: number
        size:
          default:
          - 1.0
          - 1.2
          description: Extent of the table top along world x and y, metres.
          maxItems: 2
          minItems: 2
          prefixItems:
          - exclusiveMinimum: 0.0
            maximum: 5.0
            type: number
          - exclusiveMinimum: 0.0
            maximum: 5.0
            type: number
          title: Size
          type: array
        spinning_friction:
          default: 0.0
          description: Torsional friction about the contact normal, metres (pybullet's spinningFriction).
          maximum: 0.1
          minimum: 0.0
          title: Spinning Friction
          type: number
        thickness:
          default: 0.05
          description: Thickness of the table slab, metres.
          exclusiveMinimum: 0.0
          maximum: 5.0
          title: Thickness
          type: number
      title: TableSpec
      type: object
    TargetSpec:
      additionalProperties: false
      description: 'Where an object must end up: a 6D pose (alignment) or a region (tool tasks).'
      properties:
        object:
          description: Name of the movable object the target is for.
          title: Object
          type: string
        pose:
          anyOf:
          - $ref: '#/components/schemas/Pose'
          - type: 'null'
          description: Target 6D pose; give exactly one of pose and region.
        region:
          anyOf:
          - $ref: '#/components/schemas/Region'
          - type: 'null'
          description: Target region the object's centre must lie in.
        tolerances:
          $ref: '#/components/schemas/Tolerances'
          description: Success thresholds for a pose target.
      required:
      - object
      title: TargetSpec
      type: object
    Task:
      additionalProperties: false
      description: A task record.
      properties:
        attempt:
          default: 0
          description: Current attempt (0 is the first plan, n the n-th replan).
          title: Attempt
          type: integer
        benchmark:
          anyOf:
          - type: string
          - type: 'null'
          description: Benchmark name, for benchmark scenes.
          title: Benchmark
        created_at:
          description: When the task was accepted (UTC).
          format: date-time
          title: Created At
          type: string
        error:
          anyOf:
          - $ref: '#/components/schemas/ErrorInfo'
          - type: 'null'
          description: Why the task could not run, if it errored.
        id:
          description: Task id.
          title: Id
          type: string
        instruction:
          description: The instruction.
          title: Instruction
          type: string
        options:
          $ref: '#/components/schemas/TaskOptions'
          description: Episode options.
        owner:
          anyOf:
          - type: string
          - type: 'null'
          description: Id of the API key that created the task (16 hex digits of its SHA-256, never the key); only that key
            can see the task. Null when the gateway runs without API keys.
          title: Owner
        result:
          anyOf:
          - $ref: '#/components/schemas/TaskResult'
          - type: 'null'
          description: Outcome, once finished.
        scene_source:
          description: Where the scene came from.
          enum:
          - benchmark
          - custom
          title: Scene Source
          type: string
        seed:
          description: Seed of the episode.
          title: Seed
          type: integer
        status:
          $ref: '#/components/schemas/Status'
          description: Lifecycle state.
        updated_at:
          description: Last change (UTC).
          format: date-time
          title: Updated At
          type: string
      required:
      - id
      - instruction
      - scene_source
      - seed
      - options
      - status
      - created_at
      - updated_at
      title: Task
      type: object
    TaskAccepted:
      additionalProperties: false
      description: Answer to POST /v1/tasks.
      properties:
        task_id:
          description: Id of the new (or, with a repeated Idempotency-Key, existing) task.
          title: Task Id
          type: string
      required:
      - task_id
      title: TaskAccepted
      type: object
    TaskCreate:
      additionalProperties: false
      description: Body of POST /v1/tasks.
      properties:
        instruction:
          description: Natural-language instruction.
          maxLength: 2000
          minLength: 1
          title: Instruction
          type: string
        options:
          $ref: '#/components/schemas/TaskOptions'
          description: Episode options.
        scene:
          anyOf:
          - $ref: '#/components/schemas/BenchmarkScene'
          - $ref: '#/components/schemas/CustomScene'
          description: A benchmark name and seed, or a full scene spec.
          title: Scene
      required:
      - instruction
      - scene
      title: TaskCreate
      type: object
    TaskOptions:
      additionalProperties: false
      description: Knobs of one episode.
      properties:
        max_replans:
          default: 3
          description: Replans allowed after the first plan.
          maximum: 10.0
          minimum: 0.0
          title: Max Replans
          type: integer
        n_candidates:
          default: 64
          description: Sub-goal candidates per step.
          maximum: 4096.0
          minimum: 1.0
          title: N Candidates
          type: integer
        record:
          default: false
          description: 'When the task ends, also write a Rerun recording (task.rrd: the 3D scene over simulated time, camera
            images, candidate poses, the chosen sub-goals, trajectories; open it with `rerun task.rrd`) beside its images.
            Needs the gateway''s optional extra rerun-sdk; without it the task runs and a warning is logged.'
          title: Record
          type: boolean
        seed:
          anyOf:
          - maximum: 2147483647.0
            minimum: 0.0
            type: integer
          - type: 'null'
          description: 'Seed of sampling and skills; default: the scene seed.'
          title: Seed
        subgoals:
          default: pose
          description: 'How a push, rotate or moveto step gets its sub-goal. ''pose'' (the method): 6D object poses sampled
            and checked in the digital twin around the step''s place, rendered, and one chosen by the planner. ''keypoint''
            (the paper''s ''w/o pose'' ablation, Table IV): the planner grounds the place (the target too) to a 2D keypoint,
            the gateway back-projects it through the depth image to a 3D point and puts the object''s centre at its resting
            height above it; the orientation is fixed: the current one for push and moveto, a 90-degree tip toward the keypoint
            for rotate. No twin sampling, no selection.'
          enum:
          - pose
          - keypoint
          title: Subgoals
          type: string
      title: TaskOptions
      type: object
    TaskResult:
      additionalProperties: false
      description: How the episode ended against the target.
      properties:
        in_region:
          anyOf:
          - type: boolean
          - type: 'null'
          description: 'For region targets: whether the object is inside.'
          title: In Region
        message:
          default: ''
          description: Summary for people.
          title: Message
          type: string
        moved_objects:
          description: 'Every movable object other than the target whose final pose is more than 2 cm or 10 degrees from its
            start (side effects: shoved along, knocked over or off the table); tools used count too.'
          items:
            $ref: '#/components/schemas/MovedObject'
          title: Moved Objects
          type: array
        orientation_error_deg:
          anyOf:
          - type: number
          - type: 'null'
          description: Final orientation error, degrees.
          title: Orientation Error Deg
        position_error_m:
          anyOf:
          - type: number
          - type: 'null'
          description: Final distance to the target pose, metres.
          title: Position Error M
        replans:
          default: 0
          description: Replans used.
          title: Replans
          type: integer
        success:
          description: Whether the target condition was met.
          title: Success
          type: boolean
        usage:
          anyOf:
          - $ref: '#/components/schemas/ModelUsage'
          - type: 'null'
          description: Model cost of the task's planner calls summed over its jobs (VLM backends; none for offline).
      required:
      - success
      title: TaskResult
      type: object
    Tolerances:
      additionalProperties: false
      description: Success thresholds for alignment tasks.
      properties:
        orientation_deg:
          default: 10.0
          description: Maximum geodesic orientation error, degrees, minimised over the object's symmetries.
          exclusiveMinimum: 0.0
          maximum: 180.0
          title: Orientation Deg
          type: number
        position_m:
          default: 0.03
          description: Maximum distance between object centre and target centre, metres.
          exclusiveMinimum: 0.0
          maximum: 1.0
          title: Position M
          type: number
      title: Tolerances
      type: object
  securitySchemes:
    ApiKey:
      description: An API key of GATEWAY_API_KEYS (or GATEWAY_API_KEYS_FILE), required when keys are configured.
      scheme: bearer
      type: http
info:
  description: 'Public REST API of AdaptPNP: submit a manipulation task (an instruction plus a benchmark

    name and seed, or a full scene spec), follow its episode loop as jobs and server-sent events, read the

    outcome. Errors are `Problem` bodies with a closed-set `code`.'
  title: AdaptPNP gateway
  version: 0.1.0
openapi: 3.1.0
paths:
  /healthz:
    get:
      description: The process is alive (checks nothing else).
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
      summary: Liveness
  /readyz:
    get:
      description: Pings Redis and the planner, twin and executor `/healthz`; 503 when any of them is down.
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
        '503':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Health'
          description: Redis or a downstream service is down.
      summary: Readiness
  /v1/benchmarks:
    get:
      description: The benchmark tasks a scene can name, with a default instruction for each.
      operationId: list_benchmarks
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/BenchmarkList'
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
      security:
      - ApiKey: []
      summary: List benchmark tasks
  /v1/tasks:
    post:
      description: 'Accept a task: resolve its scene, record it with its first plan job, and enqueue that job.


        The scene is `{"benchmark": name, "seed": n}` (an unknown name is answered 404 listing the known

        ones) or `{"spec": SceneSpec}`. Nothing is written when the request is rejected. With API keys

        configured, each key has a rate limit and a bound on its unfinished tasks (429 with Retry-After).'
      operationId: create_task
      parameters:
      - description: 'Optional client key (1-255 printable ASCII characters): resending the same key with the same body answers
          the same task id (header Idempotent-Replayed: true) and creates nothing; the same key with a different body is answered
          409.'
        in: header
        name: Idempotency-Key
        required: false
        schema:
          description: 'Optional client key (1-255 printable ASCII characters): resending the same key with the same body
            answers the same task id (header Idempotent-Replayed: true) and creates nothing; the same key with a different
            body is answered 409.'
          pattern: ^[\x21-\x7e]{1,255}$
          title: Idempotency-Key
          type: string
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/TaskCreate'
        required: true
      responses:
        '202':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/TaskAccepted'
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
        '409':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The Idempotency-Key was used before with a different body.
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
        '429':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The API key is over its rate limit (GATEWAY_RATE_LIMIT_PER_MIN) or has as many unfinished tasks as
            it may (GATEWAY_MAX_ACTIVE_TASKS); header Retry-After says how many seconds to wait.
          headers:
            Retry-After:
              description: Seconds to wait before retrying.
              schema:
                type: integer
        '500':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: An internal error; the message says what failed.
      security:
      - ApiKey: []
      summary: Submit a task
  /v1/tasks/{task_id}:
    get:
      description: 'The task record: status, current attempt, result once finished.'
      operationId: get_task
      parameters:
      - description: Task id, as answered by POST /v1/tasks.
        in: path
        name: task_id
        required: true
        schema:
          description: Task id, as answered by POST /v1/tasks.
          pattern: ^[A-Za-z0-9_.:-]{1,128}$
          title: Task Id
          type: string
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Task'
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
      security:
      - ApiKey: []
      summary: Read a task
  /v1/tasks/{task_id}/cancel:
    post:
      description: 'Cancel a queued or running task: its pending jobs are skipped. Cancelling twice is harmless.'
      operationId: cancel_task
      parameters:
      - description: Task id, as answered by POST /v1/tasks.
        in: path
        name: task_id
        required: true
        schema:
          description: Task id, as answered by POST /v1/tasks.
          pattern: ^[A-Za-z0-9_.:-]{1,128}$
          title: Task Id
          type: string
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Task'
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
        '409':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The task already succeeded or failed.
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
      security:
      - ApiKey: []
      summary: Cancel a task
  /v1/tasks/{task_id}/events:
    get:
      description: Replay the task's events (all, or after `Last-Event-ID`), then follow live until it ends.
      operationId: task_events
      parameters:
      - description: Task id, as answered by POST /v1/tasks.
        in: path
        name: task_id
        required: true
        schema:
          description: Task id, as answered by POST /v1/tasks.
          pattern: ^[A-Za-z0-9_.:-]{1,128}$
          title: Task Id
          type: string
      - description: Resume after this event id (like 1700000000000-0); without it the stream replays from the first event.
        in: header
        name: Last-Event-ID
        required: false
        schema:
          description: Resume after this event id (like 1700000000000-0); without it the stream replays from the first event.
          pattern: ^[0-9]{1,20}(-[0-9]{1,20})?$
          title: Last-Event-Id
          type: string
      responses:
        '200':
          content:
            text/event-stream:
              schema:
                type: string
          description: 'Server-sent events: `id:` (a stream id), `event:` (the type) and `data:` (an Event as JSON) per event,
            and a `: heartbeat` comment when idle. The stream ends after the task''s terminal event (task.succeeded, task.failed,
            task.cancelled).'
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
      security:
      - ApiKey: []
      summary: Follow a task's events
  /v1/tasks/{task_id}/jobs:
    get:
      description: The task's jobs (plan, sample, select, execute, reflect) in creation order.
      operationId: list_jobs
      parameters:
      - description: Task id, as answered by POST /v1/tasks.
        in: path
        name: task_id
        required: true
        schema:
          description: Task id, as answered by POST /v1/tasks.
          pattern: ^[A-Za-z0-9_.:-]{1,128}$
          title: Task Id
          type: string
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/JobList'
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
      security:
      - ApiKey: []
      summary: List a task's jobs
