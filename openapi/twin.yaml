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
    Candidate:
      additionalProperties: false
      description: One settled, feasible sub-goal candidate.
      properties:
        image:
          anyOf:
          - $ref: '#/components/schemas/EncodedImage'
          - type: 'null'
          description: 'Visual prompt: the candidate drawn translucent, numbered.'
        index:
          description: Rank (0 is best); the number on its visual prompt.
          minimum: 0.0
          title: Index
          type: integer
        pose:
          $ref: '#/components/schemas/Pose'
          description: Settled object pose.
        sample_id:
          description: Index of the sample in the seeded stream.
          minimum: 0.0
          title: Sample Id
          type: integer
        score:
          description: Ranking score, higher is better.
          title: Score
          type: number
        scores:
          additionalProperties:
            type: number
          description: Score terms the ranking combined.
          title: Scores
          type: object
        tool_pose:
          anyOf:
          - $ref: '#/components/schemas/Pose'
          - type: 'null'
          description: 'At a tool step (a push with params.tool): the tool''s settled pose at this sub-goal, its working face
            just behind the object along the push; none for other steps, and for candidates the ranking did not place the
            tool for.'
      required:
      - index
      - sample_id
      - pose
      - score
      title: Candidate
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
    PokeAction:
      additionalProperties: false
      description: One straight fingertip stroke on the table, in the world frame.
      properties:
        heading:
          description: 'Direction of the stroke: yaw of the motion in the xy plane, radians.'
          title: Heading
          type: number
        length:
          description: Distance the fingertips travel from start, metres.
          exclusiveMinimum: 0.0
          maximum: 0.3
          title: Length
          type: number
        start:
          description: Where the fingertips come down (x, y), metres; it must be clear of every body.
          maxItems: 2
          minItems: 2
          prefixItems:
          - type: number
          - type: number
          title: Start
          type: array
        tip_z:
          description: World height of the fingertip bottoms during the stroke, metres.
          title: Tip Z
          type: number
      required:
      - start
      - heading
      - length
      - tip_z
      title: PokeAction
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
    RelativePoke:
      additionalProperties: false
      description: 'One stroke relative to an object''s pose: it starts behind the object''s footprint and pushes into it.'
      properties:
        depth:
          description: Stroke travel beyond the footprint's back (first contact), metres.
          exclusiveMinimum: 0.0
          maximum: 0.25
          title: Depth
          type: number
        heading:
          description: 'Direction of the stroke: yaw of the motion in the xy plane, radians.'
          title: Heading
          type: number
        height:
          description: Fingertip height as a fraction of the object's current vertical extent above its lowest point (at least
            the table top plus 6 mm).
          maximum: 1.0
          minimum: 0.0
          title: Height
          type: number
        object:
          description: The movable object whose current pose the stroke is placed against.
          title: Object
          type: string
        offset:
          description: 'Where the stroke line passes the object''s centre, across the heading, as a fraction of the footprint''s
            half width (positive: to the left of the motion).'
          maximum: 1.0
          minimum: -1.0
          title: Offset
          type: number
      required:
      - object
      - heading
      - offset
      - depth
      - height
      title: RelativePoke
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
    RolloutOutcome:
      additionalProperties: false
      description: What one sequence did in the twin.
      properties:
        actions:
          description: 'Per poke: the world-frame stroke simulated (a relative poke resolved).'
          items:
            $ref: '#/components/schemas/PokeAction'
          title: Actions
          type: array
        blocked:
          description: 'Per poke: the fingertips could not come down at its start (something there); nothing moved.'
          items:
            type: boolean
          title: Blocked
          type: array
        poses:
          description: Every movable object's pose after each poke, in order.
          items:
            additionalProperties:
              $ref: '#/components/schemas/Pose'
            type: object
          title: Poses
          type: array
        sequence_id:
          description: Index of the sequence in the request.
          minimum: 0.0
          title: Sequence Id
          type: integer
      required:
      - sequence_id
      - poses
      - blocked
      title: RolloutOutcome
      type: object
    RolloutRequest:
      additionalProperties: false
      description: Simulate sequences of pokes from the current object poses, each sequence from the same start state.
      properties:
        chunk_size:
          default: 8
          description: Sequences per unit of work (one Celery task in celery mode).
          maximum: 1024.0
          minimum: 1.0
          title: Chunk Size
          type: integer
        hand_above_tip_m:
          default: 0.0465
          description: Height of the hand's lower face above the fingertips, metres.
          maximum: 0.5
          minimum: 0.0
          title: Hand Above Tip M
          type: number
        hand_half_extents:
          anyOf:
          - maxItems: 3
            minItems: 3
            prefixItems:
            - type: number
            - type: number
            - type: number
            type: array
          - type: 'null'
          default:
          - 0.014
          - 0.106
          - 0.05
          description: 'Half extents of the hand''s box above the fingers, metres; null: fingers only.'
          title: Hand Half Extents
        object_poses:
          additionalProperties:
            $ref: '#/components/schemas/Pose'
          description: Current pose of each movable object; missing ones start at the scene's.
          title: Object Poses
          type: object
        pusher_half_extents:
          default:
          - 0.014
          - 0.026
          - 0.0305
          description: Half extents of the fingers' box (bottom at the fingertips) along the stroke, across it and vertically,
            metres.
          maxItems: 3
          minItems: 3
          prefixItems:
          - type: number
          - type: number
          - type: number
          title: Pusher Half Extents
          type: array
        scene:
          $ref: '#/components/schemas/SceneSpec'
          description: The scene (its fixtures and objects); poses below override its objects'.
        sequences:
          description: Poke sequences to roll out, each from the current poses; a relative poke is placed at the pose its
            object is in when the poke starts (after the sequence's earlier pokes).
          items:
            items:
              anyOf:
              - $ref: '#/components/schemas/PokeAction'
              - $ref: '#/components/schemas/RelativePoke'
            maxItems: 8
            minItems: 1
            type: array
          maxItems: 1024
          minItems: 1
          title: Sequences
          type: array
        settle_s:
          default: 0.4
          description: Simulated seconds after each stroke (pusher withdrawn) for the objects to come to rest.
          maximum: 5.0
          minimum: 0.0
          title: Settle S
          type: number
        speed_mps:
          default: 0.12
          description: Fingertip speed during a stroke, m/s.
          exclusiveMinimum: 0.0
          maximum: 0.5
          title: Speed Mps
          type: number
      required:
      - scene
      - sequences
      title: RolloutRequest
      type: object
    RolloutResult:
      additionalProperties: false
      description: Every sequence's outcome, in request order.
      properties:
        chunks:
          description: Units of work the sequences were cut into.
          title: Chunks
          type: integer
        elapsed_s:
          default: 0.0
          description: Wall time of the request in the twin, seconds.
          title: Elapsed S
          type: number
        outcomes:
          description: One outcome per sequence, in request order.
          items:
            $ref: '#/components/schemas/RolloutOutcome'
          title: Outcomes
          type: array
        sim_elapsed_s:
          default: 0.0
          description: Seconds spent simulating, summed over the chunks.
          title: Sim Elapsed S
          type: number
        workers:
          description: Process ids that simulated the chunks.
          items:
            type: integer
          title: Workers
          type: array
      required:
      - outcomes
      - chunks
      title: RolloutResult
      type: object
    SampleRequest:
      additionalProperties: false
      description: Sample sub-goal poses for one plan step around an anchor point.
      properties:
        anchor:
          description: World point to sample around, metres.
          maxItems: 3
          minItems: 3
          prefixItems:
          - type: number
          - type: number
          - type: number
          title: Anchor
          type: array
        anchor_pose:
          anyOf:
          - $ref: '#/components/schemas/Pose'
          - type: 'null'
          description: 'For a moveto whose place is a pose (the task''s target): that pose. The candidates then rest on the
            face it rests on (its heading is still sampled around anchor_yaw), not on the held object''s current face; default:
            the current face, or the most stable faces when the held object rests on none.'
        anchor_yaw:
          anyOf:
          - type: number
          - type: 'null'
          description: 'Heading to sample around, radians; default: the object''s current heading.'
          title: Anchor Yaw
        chunk_size:
          default: 32
          description: Candidates per worker task when fanned out over Celery.
          maximum: 4096.0
          minimum: 1.0
          title: Chunk Size
          type: integer
        held_in_hand:
          anyOf:
          - $ref: '#/components/schemas/Pose'
          - type: 'null'
          description: 'For a moveto of a held object: its pose in the hand''s frame (the observation''s held.in_hand). Reachability
            is then checked for the hand pose that puts the object at each candidate; default: an estimated top-down hold.'
        n_candidates:
          default: 64
          description: Candidates to simulate.
          maximum: 4096.0
          minimum: 1.0
          title: N Candidates
          type: integer
        next_step:
          anyOf:
          - $ref: '#/components/schemas/PlanStep'
          - type: 'null'
          description: The step after this one, if any; ranking favours candidates that suit it (e.g. an overhang before a
            grasp).
        object_poses:
          additionalProperties:
            $ref: '#/components/schemas/Pose'
          description: Current poses of movable objects; objects not listed stay at the spec's pose.
          title: Object Poses
          type: object
        position_radius_m:
          default: 0.02
          description: Radius of the disc sampled around the anchor, metres.
          maximum: 0.5
          minimum: 0.0
          title: Position Radius M
          type: number
        render:
          default: true
          description: Render visual prompts for the returned candidates.
          title: Render
          type: boolean
        scene:
          $ref: '#/components/schemas/SceneSpec'
          description: The scene to rehearse in (the twin builds it without the arm).
        seed:
          default: 0
          description: Seed of the candidate sampler; same seed, same candidates.
          title: Seed
          type: integer
        step:
          $ref: '#/components/schemas/PlanStep'
          description: The step to sample a sub-goal for.
        top_k:
          default: 4
          description: Candidates to rank, render and return.
          maximum: 8.0
          minimum: 1.0
          title: Top K
          type: integer
        yaw_range_rad:
          default: 0.35
          description: Half-width of the heading interval sampled, radians.
          maximum: 3.1416
          minimum: 0.0
          title: Yaw Range Rad
          type: number
      required:
      - scene
      - step
      - anchor
      title: SampleRequest
      type: object
    SampleResult:
      additionalProperties: false
      description: Ranked feasible candidates and what was rejected.
      properties:
        candidates:
          description: Top candidates, best first.
          items:
            $ref: '#/components/schemas/Candidate'
          title: Candidates
          type: array
        chunks:
          default: 1
          description: Worker tasks the job was split into.
          title: Chunks
          type: integer
        elapsed_s:
          description: Wall time of the sampling job, seconds.
          title: Elapsed S
          type: number
        n_feasible:
          description: Candidates that passed the feasibility filter.
          title: N Feasible
          type: integer
        n_sampled:
          description: Candidates simulated.
          title: N Sampled
          type: integer
        rejected:
          additionalProperties:
            type: integer
          description: Rejected candidates by reason.
          title: Rejected
          type: object
      required:
      - candidates
      - n_sampled
      - n_feasible
      - elapsed_s
      title: SampleResult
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
  description: 'Digital twin of AdaptPNP: samples sub-goal object poses for a plan step around an anchor point,

    settles each candidate in pybullet (the scene without the arm), drops the infeasible ones (toppled, fallen off,

    interpenetrating, outside the workspace, never settled), ranks the rest by reachability and renders the top ones

    as numbered visual prompts. In celery mode the candidates are simulated by twin workers over Redis.'
  title: AdaptPNP twin
  version: 0.1.0
openapi: 3.1.0
paths:
  /healthz:
    get:
      description: The process is up.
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
      description: 'Ready to sample: inline mode always; celery mode when Redis answers and at least one worker does.'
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
          description: 'Not ready: a dependency is missing.'
      summary: Readiness
  /v1/rollouts:
    post:
      description: 'Every sequence simulated from the given poses with a kinematic fingertip; the poses after each poke.


        422 with code ``invalid_request`` for poses of objects the scene does not have.'
      operationId: rollouts
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/RolloutRequest'
        required: true
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/RolloutResult'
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
        '503':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The twin workers or their Redis cannot be reached.
        '504':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The twin workers did not finish in time.
      security:
      - InternalToken: []
      summary: Roll out end-effector poke sequences from the current poses (the MPPI baseline's model)
  /v1/sample:
    post:
      description: 'Feasible sub-goal poses around the anchor, best first, the top ones with visual prompts.


        422 with code ``invalid_request`` for a bad request (unknown object, anchor off the support

        surface, a primitive without a sampler) and with code ``no_feasible_subgoal`` when every

        candidate was rejected (the message gives the counts by reason).'
      operationId: sample_subgoals
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/SampleRequest'
        required: true
      responses:
        '200':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/SampleResult'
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
        '503':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The twin workers or their Redis cannot be reached.
        '504':
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Problem'
          description: The twin workers did not finish in time.
      security:
      - InternalToken: []
      summary: Sample, settle, filter, rank and render sub-goal candidates for one plan step
