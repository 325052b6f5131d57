<?xml version="1.0" encoding="UTF-8"?>
<!-- The episode deployment with memory and the skill gateway hosted in processes of their own
     (episode.xml keeps them in process `agent`), so that the fault matrix (tests/system/test_faults.cpp)
     can kill just one of them. Memory keeps the agent process's policy (never, required): it holds
     the model's step history, which a fresh instance would not have. The skill gateway is stateless
     once the episode is routed: restarted on failure, like io and flight. -->
<deployment name="episode-split" extends="../../../deployment/episode.xml">
  <process name="skill_gateway" restart="on-failure" max-restarts="3">
    <component name="skill_gateway" type="skill_gateway.Gateway"/>
  </process>

  <process name="memory">
    <component name="memory" type="memory.Memory">
      <param name="memory_steps" value="8"/>
      <param name="summary" value="${arg.memory_summary}"/>
      <param name="enabled" value="${arg.memory}"/>
    </component>
  </process>

  <process name="agent">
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
</deployment>
