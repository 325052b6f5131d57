# Scenarios of the official MCP conformance suite (server mode) that SpaceMind's tool server is
# expected to fail, and why. Everything else (server-initialize, ping, tools-list,
# server-sse-multiple-streams, dns-rebinding-protection) must pass.
server:
  # The suite calls demo tools (test_simple_text, test_image_content, test_audio_content,
  # test_embedded_resource, test_multiple_content_types, test_tool_with_logging,
  # test_error_handling, test_tool_with_progress, test_sampling, test_elicitation, ...) that a
  # spacecraft's tool server does not have; our tools are covered by tests/programs/test_mcp.cpp and the
  # official TypeScript client instead.
  - tools-call-simple-text
  - tools-call-image
  - tools-call-audio
  - tools-call-embedded-resource
  - tools-call-mixed-content
  - tools-call-with-logging
  - tools-call-error
  - tools-call-with-progress
  - tools-call-sampling
  - tools-call-elicitation
  - elicitation-sep1034-defaults
  - elicitation-sep1330-enums
  # Capabilities the server does not offer (it declares tools only): logging, completion,
  # resources and prompts.
  - logging-set-level
  - completion-complete
  - resources-list
  - resources-read-text
  - resources-read-binary
  - resources-templates-read
  - resources-subscribe
  - resources-unsubscribe
  - prompts-list
  - prompts-get-simple
  - prompts-get-with-args
  - prompts-get-embedded-resource
  - prompts-get-with-image
