components:
  schemas:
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
    EpisodeCreate:
      additionalProperties: false
      description: 'Start an episode: build the scene with the arm. Creating an existing id is a no-op returning it.'
      properties:
        episode_id:
          description: Caller-chosen id (the task id).
          pattern: ^[A-Za-z0-9_.:-]{1,128}$
          title: Episode Id
          type: string
        scene:
          $ref: '#/components/schemas/SceneSpec'
          description: The scene to build.
        seed:
          default: 0
          description: Seed for any randomness in the episode (0..2^31-1).
          maximum: 2147483647.0
          minimum: 0.0
          title: Seed
          type: integer
      required:
      - episode_id
      - scene
      title: EpisodeCreate
      type: object
    EpisodeInfo:
      additionalProperties: false
      description: An episode as the executor keeps it.
      properties:
        episode_id:
          description: Episode id.
          title: Episode Id
          type: string
        sim_time_s:
          description: Simulated time, seconds.
          title: Sim Time S
          type: number
        steps_executed:
          description: Steps executed so far.
          title: Steps Executed
          type: integer
      required:
      - episode_id
      - steps_executed
      - sim_time_s
      title: EpisodeInfo
      type: object
    EpisodeLease:
      additionalProperties: false
      description: A live episode and how long it has been idle.
      properties:
        episode_id:
          description: Episode id (the task id).
          title: Episode Id
          type: string
        idle_s:
          description: Seconds since its last create, observe or step.
          title: Idle S
          type: number
      required:
      - episode_id
      - idle_s
      title: EpisodeLease
      type: object
    EpisodeLeases:
      additionalProperties: false
      description: The executor's live episodes, least recently used first.
      properties:
        episodes:
          description: Live episodes.
          items:
            $ref: '#/components/schemas/EpisodeLease'
          title: Episodes
          type: array
        lease_s:
          anyOf:
          - type: number
          - type: 'null'
          description: Seconds an idle episode stays reserved for its task.
          title: Lease S
        max_episodes:
          description: Slots (EXECUTOR_MAX_EPISODES).
          title: Max Episodes
          type: integer
      required:
      - episodes
      - max_episodes
      - lease_s
      title: EpisodeLeases
      type: object
    EpisodeState:
      additionalProperties: false
      description: 'An episode''s state without images: poses, the grasp and the structured description (nothing is rendered).'
      properties:
        description:
          $ref: '#/components/schemas/SceneDescription'
          description: Structured scene description, as in an observation.
        episode_id:
          description: Episode id.
          title: Episode Id
          type: string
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
        sim_time_s:
          description: Simulated time, seconds.
          title: Sim Time S
          type: number
        steps_executed:
          description: Steps executed so far.
          title: Steps Executed
          type: integer
      required:
      - episode_id
      - steps_executed
      - sim_time_s
      - object_poses
      - description
      title: EpisodeState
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
    ExecutionFeedback:
      additionalProperties: false
      description: 'What a step did: success, or a closed-set error code with a message.'
      properties:
        actions:
          default: 0
          description: Low-level actions (e.g. pushes) the skill made.
          title: Actions
          type: integer
        error:
          anyOf:
          - $ref: '#/components/schemas/ErrorInfo'
          - type: 'null'
          description: Why not, when it failed.
        log:
          description: Short progress lines from the skill.
          items:
            type: string
          title: Log
          type: array
        motion:
          anyOf:
          - $ref: '#/components/schemas/MotionRecording'
          - type: 'null'
          description: The step's recorded motion (arm joints and object poses at EXECUTOR_RECORD_HZ), for replays; null when
            recording is off.
        object_poses:
          additionalProperties:
            $ref: '#/components/schemas/Pose'
          description: Object poses after the step.
          title: Object Poses
          type: object
        orientation_error_deg:
          anyOf:
          - type: number
          - type: 'null'
          description: Symmetry-aware orientation error to the sub-goal after the step, degrees.
          title: Orientation Error Deg
        position_error_m:
          anyOf:
          - type: number
          - type: 'null'
          description: Distance to the sub-goal after the step.
          title: Position Error M
        sim_time_s:
          default: 0.0
          description: Simulated time the step took, seconds.
          title: Sim Time S
          type: number
        step_id:
          description: The request's idempotency key.
          title: Step Id
          type: string
        success:
          description: Whether the step reached its sub-goal.
          title: Success
          type: boolean
      required:
      - step_id
      - success
      - object_poses
      title: ExecutionFeedback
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
    MotionFrame:
      additionalProperties: false
      description: 'One sample of a step''s motion: the arm''s joints and every movable object''s pose.'
      properties:
        joints:
          description: Joint angles (radians) or finger positions (metres), in the order of the recording's joint_indices.
          items:
            type: number
          title: Joints
          type: array
        objects:
          additionalProperties:
            items:
              type: number
            type: array
          description: 'Pose of each movable object: [x, y, z] in metres (world frame) then the unit quaternion [x, y, z,
            w].'
          title: Objects
          type: object
        t:
          description: Simulated seconds since the step started.
          title: T
          type: number
      required:
      - t
      - joints
      - objects
      title: MotionFrame
      type: object
    MotionRecording:
      additionalProperties: false
      description: A step's motion sampled at a modest rate, enough to replay it (not to re-simulate it).
      properties:
        frames:
          description: Samples in time order.
          items:
            $ref: '#/components/schemas/MotionFrame'
          title: Frames
          type: array
        joint_indices:
          description: pybullet joint indices of the Panda URDF the joints fill.
          items:
            type: integer
          title: Joint Indices
          type: array
        rate_hz:
          description: Samples per simulated second.
          title: Rate Hz
          type: number
      required:
      - rate_hz
      - joint_indices
      title: MotionRecording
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
    StepRequest:
      additionalProperties: false
      description: Execute one plan step, driving the object to the sub-goal pose.
      properties:
        orientation_tolerance_deg:
          default: 5.0
          description: The skill stops when the heading error is under this, degrees.
          exclusiveMinimum: 0.0
          maximum: 180.0
          title: Orientation Tolerance Deg
          type: number
        position_tolerance_m:
          default: 0.015
          description: The skill stops when the object is this close to the sub-goal, metres.
          exclusiveMinimum: 0.0
          maximum: 0.5
          title: Position Tolerance M
          type: number
        step:
          $ref: '#/components/schemas/PlanStep'
          description: The primitive and its discrete parameters.
        step_id:
          description: 'Idempotency key (the execute job id): a repeated id returns the stored feedback, nothing moves.'
          pattern: ^[A-Za-z0-9_.:-]{1,128}$
          title: Step Id
          type: string
        subgoal:
          anyOf:
          - $ref: '#/components/schemas/Pose'
          - type: 'null'
          description: Sub-goal object pose from the twin (none for release).
        time_budget_s:
          default: 120.0
          description: Simulated-time budget of the skill, seconds.
          exclusiveMinimum: 0.0
          maximum: 600.0
          title: Time Budget S
          type: number
      required:
      - step_id
      - step
      title: StepRequest
      type: object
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
    InternalToken:
      description: The stack's service-to-service token (ADAPTPNP_INTERNAL_TOKEN), required when it is set.
      scheme: bearer
      type: http
info:
  description: 'The execution environment of AdaptPNP: a Franka Panda in pybullet with the scene of a task, and the

    skills that drive objects to sub-goal poses (push, grasp, moveto, release).


    An episode is created once per task (`POST /v1/episodes`, idempotent by id). Steps are idempotent by

    `step_id`: a repeated id returns the stored feedback and moves nothing. A failed step reports a

    closed-set error code; the world is never rolled back.

    '
  title: AdaptPNP executor
  version: 0.1.0
openapi: 3.1.0
paths:
  /healthz:
    get:
      description: The process answers.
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
      description: The simulator can start a physics client.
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
          description: Service Unavailable
      summary: Readiness
  /v1/episodes:
    get:
      description: The live episodes and their idle times (the gateway's reaper deletes those of finished or lost tasks).
      operationId: list_episodes
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/EpisodeLeases'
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
      - InternalToken: []
      summary: List live episodes
    post:
      description: Build the scene with the arm; a repeated id answers 200 with the existing episode (nothing rebuilt).
      operationId: create_episode
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/EpisodeCreate'
        required: true
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/EpisodeInfo'
          description: The episode already existed; returned unchanged.
        '201':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/EpisodeInfo'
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
        '429':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: Every episode slot is held by a live task; retry after the Retry-After seconds.
        '500':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: An internal error; the message says what failed.
      security:
      - InternalToken: []
      summary: Create an episode (idempotent by id)
  /v1/episodes/{episode_id}:
    delete:
      description: Free the episode's simulation.
      operationId: delete_episode
      parameters:
      - in: path
        name: episode_id
        required: true
        schema:
          title: Episode Id
          type: string
      responses:
        '204':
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
          description: No live episode has this id.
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
      - InternalToken: []
      summary: Delete an episode
    get:
      description: Steps executed and simulated time of an episode.
      operationId: get_episode
      parameters:
      - in: path
        name: episode_id
        required: true
        schema:
          title: Episode Id
          type: string
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/EpisodeInfo'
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
          description: No live episode has this id.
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
      - InternalToken: []
      summary: Get an episode
  /v1/episodes/{episode_id}/observation:
    get:
      description: RGB image (and depth), object poses, camera matrices and a scene description, with the arm folded away.
      operationId: get_observation
      parameters:
      - in: path
        name: episode_id
        required: true
        schema:
          title: Episode Id
          type: string
      - description: Include the depth image.
        in: query
        name: depth
        required: false
        schema:
          default: true
          description: Include the depth image.
          title: Depth
          type: boolean
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Observation'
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
          description: No live episode has this id.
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
      - InternalToken: []
      summary: Observe an episode
  /v1/episodes/{episode_id}/state:
    get:
      description: 'Object poses, the grasp and the step count, without rendering: what reading a pose needs (an observation

        renders two camera views, about 0.2 s).'
      operationId: get_state
      parameters:
      - in: path
        name: episode_id
        required: true
        schema:
          title: Episode Id
          type: string
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/EpisodeState'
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
          description: No live episode has this id.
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
      - InternalToken: []
      summary: Read an episode's poses
  /v1/episodes/{episode_id}/steps:
    post:
      description: 'Run the step''s skill to completion. A failed skill is a 200 with ``success: false`` and an error code;

        a step naming an unknown object, or a push/moveto without a sub-goal, is a 422.'
      operationId: execute_step
      parameters:
      - in: path
        name: episode_id
        required: true
        schema:
          title: Episode Id
          type: string
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/StepRequest'
        required: true
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ExecutionFeedback'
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
          description: No live episode has this id.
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
      - InternalToken: []
      summary: Execute a plan step (idempotent by step_id)
