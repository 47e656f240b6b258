# Redocly CLI's linter for docs/openapi.json (ctest api.openapi_lint, zero errors and zero
# warnings). Its recommended rules, with the ones below made stricter; rules are switched off
# only for a named place, in .redocly.lint-ignore.yaml, each with its reason.
extends:
  - recommended
rules:
  operation-operationId: error
  operation-operationId-unique: error
  operation-operationId-url-safe: error
  operation-summary: error
  operation-tag-defined: error
  operation-4xx-response: error
  tag-description: error
  info-license: error
  no-unused-components: error
  no-invalid-media-type-examples: error
  no-invalid-schema-examples: error
  security-defined: error
  no-server-example.com: error
  path-parameters-defined: error
  no-ambiguous-paths: error
