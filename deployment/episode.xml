<?xml version="1.0" encoding="UTF-8"?>
<!-- One closed-loop episode on the embedded simulator: redis-server, sm-sim (AirSim capture
     semantics), the stand-in model server, gateway_redis, the flight components (perception,
     control, knowledge, tools), the agent with its skill gateway and memory, the referee (the only
     reader of hidden truth) and health. `spacemind run` launches this file with its arguments and
     follows the episode; `spacemind launch deployment/episode.xml --arg task=...` runs it bare.
     Each value is stated once: as an <arg>, or in <defaults> for every component that takes it. -->
<deployment name="episode" domain="46" transport="loopback">
  <arg name="task" default="rendezvous-hold-front" doc="manifest task"/>
  <arg name="satellite" default="CAPSTONE" doc="CAPSTONE, IBEX, BioSentinel, New_Horizons, Huygens"/>
  <arg name="mode" default="standard" doc="standard, react, prospective"/>
  <arg name="condition" default="C1" doc="initial condition C1-C3"/>
  <arg name="protocol" default="spacemind" doc="whose semantics the numbers follow: paper (the paper's experiments) or spacemind (ours); README: the differences table"/>
  <arg name="backend_simulated" default="true" doc="the backend is a simulator (sm-sim here): protocol=paper's motion envelope is refused otherwise"/>
  <arg name="condition_set" default="" doc="the variant of C1-C3: paper (C2 underexposed, C3 overexposed, every task) or reference-code (exposure only for the inspection); empty: the protocol's"/>
  <arg name="stress" default="none" doc="stress presets, comma-separated (E1, E3N, E4L, ...), or none"/>
  <arg name="anomaly" default="none" doc="an anomaly variant of the target (wing_missing, antenna_broken, tumbling; see config/sim/satellites.json), or none"/>
  <arg name="mesh_dir" default="" doc="the simulator flies DIR/&lt;satellite&gt;.fbx (the NASA meshes) where it exists, else the procedural model; empty: procedural"/>
  <arg name="dynamics" default="kinematic" doc="kinematic (delta-v in m) or cw (Clohessy-Wiltshire, delta-v in m/s)"/>
  <arg name="tool_profile" default="hybrid_nav" doc="tool profile"/>
  <arg name="model" default="standin" doc="model alias in config/models.json"/>
  <arg name="vlm_url" default="${vlm.url}/v1" doc="OpenAI-compatible endpoint (default: the stand-in started here)"/>
  <arg name="episode_id" default="episode" doc="episode name"/>
  <arg name="episode_dir" default="runs/episode" doc="episode folder: steps.jsonl, trace/, frames/, summary.json"/>
  <arg name="delta_v_budget" default="0" doc="delta-v budget in the ledger's unit, m (kinematic) or m/s (cw); 0: none"/>
  <arg name="max_steps" default="50" doc="step limit"/>
  <arg name="max_wall_s" default="1800" doc="wall-clock limit of the episode, s; ends as wall_time_exceeded (0: none)"/>
  <arg name="model_id" default="" doc="the model name the endpoint serves (empty: the alias's)"/>
  <arg name="standin_faults" default="none" doc="stand-in fault rates, e.g. server_error=1 or malformed=0.2,seed=3"/>
  <arg name="standin_latency" default="0" doc="the stand-in's time per call, s (a served model's pace; 0: at once)"/>
  <arg name="sensor_outage_after" default="0" doc="fault injection: the simulator stops capturing after N frames (0: never)"/>
  <arg name="observation_timeout" default="10" doc="longest wait for a new observation, s"/>
  <arg name="memory_summary" default="rule" doc="long-term memory summary: rule or llm"/>
  <arg name="judge" default="rubric" doc="inspection scoring: rubric, or llm (a model judge beside the rubric)"/>
  <arg name="seed" default="1" doc="the simulator's random seed (noise, dropouts)"/>
  <arg name="memory" default="true" doc="ablation: false gives the model no memory context"/>
  <arg name="knowledge" default="true" doc="ablation: false makes knowledge_base report that none is available"/>
  <arg name="routing" default="true" doc="ablation: false skips the routing call (the task's declared skills)"/>
  <arg name="flavour" default="airsim" doc="capture semantics of the simulated backend: airsim, threejs or agv"/>
  <arg name="learned_workspace" default="" doc="self-evolution: the learned-skill workspace the agent applies and the evolution component writes (empty: evolution off)"/>
  <arg name="completion" default="capture_stamp" doc="motion completion: capture_stamp (a backend that captures after each command), or timed (a streaming robot that never acknowledges: flavour agv, the lab)"/>
  <arg name="degrees_of_freedom" default="6" doc="6, or 3 for a planar robot (flavour agv): dz, dpitch and droll are refused with a reason"/>
  <arg name="max_translation" default="3.0" doc="control: the largest translation per step, m"/>
  <arg name="keep_out" default="1.0" doc="control: the closest the camera's path may come to a LiDAR return, m"/>
  <arg name="redis_host" default="${redis.host}" doc="the backend's Redis (default: the redis-server started here)"/>
  <arg name="redis_port" default="${redis.port}" doc="its port"/>
  <arg name="redis_password_file" default="" doc="a file holding its password (AUTH; mode 600), empty for none: never the password itself, which argv and logs would show"/>
  <arg name="redis_password_env" default="" doc="or: the environment variable holding its password"/>
  <arg name="key_prefix" default="" doc="prefix of the latest_* keys (the lab's sensor bridge uses agv_test:)"/>
  <arg name="lidar_frame" default="body" doc="the frame the backend writes latest_lidar_data in: body (x forward, y right, z down: sm-sim, AirSim, Three.js) or rep103 (ROS: y left, z up: the lab robot's LaserScan bridge); gateway_redis converts it to the body frame"/>
  <arg name="approval" default="none" doc="operator in the loop: each (every motion), translations, or none"/>
  <arg name="approval_timeout" default="120" doc="longest wait for the operator's decision on a motion, s (then a safe hold)"/>
  <arg name="tool_timeout" default="30" doc="longest wait for a tool's result, s (with approval: more than approval_timeout)"/>
  <arg name="verdict" default="truth" doc="who judges: truth (the referee, from hidden truth) or operator (no truth: an operator's verdict ends the episode)"/>
  <arg name="auto_start" default="true" doc="false: the agent waits for a begin_episode command (warm episodes: the campaign runner keeps the deployment up)"/>

  <defaults>
    <param name="model" value="${arg.model}"/>
    <param name="base_url" value="${arg.vlm_url}"/>
    <param name="model_id" value="${arg.model_id}"/>
    <param name="trace_dir" value="${arg.episode_dir}/trace"/>
    <param name="episode_dir" value="${arg.episode_dir}"/>
    <param name="satellite" value="${arg.satellite}"/>
    <param name="condition" value="${arg.condition}"/>
    <param name="protocol" value="${arg.protocol}"/>
    <param name="tool_profile" value="${arg.tool_profile}"/>
    <param name="observation_timeout_s" value="${arg.observation_timeout}"/>
  </defaults>

  <service name="redis" type="redis-server"/>
  <service name="vlm" type="exec"
           command="${spacemind.bin}/sm-vlm-standin --port ${port} --faults ${arg.standin_faults} --latency-s ${arg.standin_latency}"/>
  <service name="sim" type="exec" ready="none" scene-reset="true"
           command="${spacemind.bin}/sm-sim --redis-port ${redis.port} --satellite ${arg.satellite} --flavour ${arg.flavour} --lidar-frame ${arg.lidar_frame} --seed ${arg.seed} --task ${arg.task} --condition ${arg.condition} --protocol ${arg.protocol} --condition-set ${arg.condition_set} --stress ${arg.stress} --anomaly ${arg.anomaly} --mesh-dir ${arg.mesh_dir} --dynamics ${arg.dynamics} --outage-after ${arg.sensor_outage_after} --truth-log ${arg.episode_dir}/sim-truth.jsonl --capture-on-start"/>

  <process name="io" restart="on-failure" max-restarts="3">
    <component name="gateway_redis" type="gateway.Redis">
      <param name="redis_host" value="${arg.redis_host}"/>
      <param name="redis_port" value="${arg.redis_port}"/>
      <param name="redis_password_file" value="${arg.redis_password_file}"/>
      <param name="redis_password_env" value="${arg.redis_password_env}"/>
      <param name="key_prefix" value="${arg.key_prefix}"/>
      <param name="lidar_frame" value="${arg.lidar_frame}"/>
    </component>
  </process>

  <process name="flight" restart="on-failure" max-restarts="3">
    <component name="perception" type="perception.Perception">
      <param name="hfov_deg" value="50"/>
    </component>
    <component name="control" type="control.Control">
      <param name="max_translation_m" value="${arg.max_translation}"/>
      <param name="max_rotation_deg" value="30"/>
      <param name="keep_out_m" value="${arg.keep_out}"/>
      <param name="delta_v_budget" value="${arg.delta_v_budget}"/>
      <param name="dynamics" value="${arg.dynamics}"/>
      <param name="completion" value="${arg.completion}"/>
      <param name="degrees_of_freedom" value="${arg.degrees_of_freedom}"/>
      <param name="approval" value="${arg.approval}"/>
      <param name="approval_timeout_s" value="${arg.approval_timeout}"/>
      <param name="backend_simulated" value="${arg.backend_simulated}"/>
    </component>
    <component name="knowledge" type="knowledge.Knowledge">
      <param name="enabled" value="${arg.knowledge}"/>
    </component>
    <component name="tools" type="tools.Tools">
      <param name="call_timeout_s" value="${arg.tool_timeout}"/>
    </component>
  </process>

  <process name="agent">
    <component name="skill_gateway" type="skill_gateway.Gateway"/>
    <component name="memory" type="memory.Memory">
      <param name="memory_steps" value="8"/>
      <param name="summary" value="${arg.memory_summary}"/>
      <param name="enabled" value="${arg.memory}"/>
    </component>
    <component name="agent" type="agent.Agent">
      <param name="task" value="${arg.task}"/>
      <param name="mode" value="${arg.mode}"/>
      <param name="episode_id" value="${arg.episode_id}"/>
      <param name="max_steps" value="${arg.max_steps}"/>
      <param name="max_wall_s" value="${arg.max_wall_s}"/>
      <param name="route" value="${arg.routing}"/>
      <param name="auto_start" value="${arg.auto_start}"/>
      <param name="learned_workspace" value="${arg.learned_workspace}"/>
      <param name="tool_timeout_s" value="${arg.tool_timeout}"/>
    </component>
  </process>

  <process name="referee">
    <component name="referee" type="referee.Referee">
      <param name="judge" value="${arg.judge}"/>
      <param name="anomaly" value="${arg.anomaly}"/>
      <param name="verdict" value="${arg.verdict}"/>
      <param name="condition_set" value="${arg.condition_set}"/>
    </component>
  </process>

  <!-- self-evolution: reflects on each verdict when learned_workspace is set (else it only listens) -->
  <process name="evolution">
    <component name="evolution" type="evolution.Evolution">
      <param name="workspace" value="${arg.learned_workspace}"/>
      <param name="task" value="${arg.task}"/>
      <param name="mode" value="${arg.mode}"/>
    </component>
  </process>

  <!-- health watches every other component of the deployment (its `watch` param defaults to that) -->
  <process name="health" restart="on-failure" max-restarts="3">
    <component name="health" type="health.Monitor"/>
  </process>
</deployment>
