$schema: "https://json-schema.org/draft/2020-12/schema"
description: One row of the sample sheet (TSV); unknown columns are rejected.
type: object
additionalProperties: false
required: [sample, path]
properties:
  sample:
    type: string
    pattern: "^[A-Za-z0-9_.-]+$"
    description: Unique sample id.
  path:
    type: string
    minLength: 1
    description: Shape file, relative to the sheet's folder or absolute.
  group:
    type: string
    pattern: "^[A-Za-z0-9_.-]*$"
    description: >-
      A unit the sample belongs to (e.g. a Bayon face tower); with this column the `groups`
      stage runs (Sec. 4.2.2). Empty: a group of one, named by the sample id.
  x:
    type: number
    description: Position of the group or sample on a site plan.
  y:
    type: number
    description: Position of the group or sample on a site plan.
  label:
    type: string
    description: Known sub-category, used only to evaluate the clustering.
  scale:
    type: number
    exclusiveMinimum: 0
    description: Manual override of the Eq. (8) RMS scale, in input units.
  landmarks:
    type: string
    description: >-
      CSV of manually picked landmarks (header x,y or x,y,z; row k the same point on every
      sample), relative to the sheet's folder or absolute. With `match.method: mls`, a sample
      and the template that both have landmarks use them as the control points of Eq. (9).
