// The service's 422 sentences, put next to the form field they are about, in the site manager's words.
// A request validation error reads "the request is not valid: body.dumps.0: Value error, ...; body.fleet.0.count: ..."
// (backend/errors.py); an engine refusal is one sentence with `field` set or not ("face F1's toe ... is off ...").

export interface Refusal {
  // Dotted path into the request ("dumps.0.truck_count"), "" when the service named no field.
  field: string;
  sentence: string;
}

const VALIDATION_PREFIX = "the request is not valid: ";
const LOCATION = /(?:^|; )(body(?:\.[A-Za-z0-9_]+)*): /g;

// What the wire names are called on the form.
const FIELD_WORDS: Record<string, string> = {
  truck_count: "truck count",
  haul_rate_t_per_h: "haul rate (t/h)",
  truck_payload_kg: "truck payload",
  capacity_bank_m3: "fill capacity (bank m³)",
  machine_rate_per_h: "machine rate per hour",
  operator_rate_per_h: "operator rate per hour",
  machine_model: "machine",
  shift_length_h: "shift length",
  block_length_h: "block length",
  fuel_price_per_l: "fuel price per litre",
  max_operating_cost: "maximum operating cost",
  heading_rad: "heading",
  dump_ids: "dump points",
  region_id: "cut region",
  x_m: "x",
  y_m: "y",
  start_x_m: "start x",
  start_y_m: "start y",
  cell_size_m: "cell size",
  tolerance_m: "tolerance",
  advance_points: "advance points",
  cycle_time_cv: "cycle-time variation",
};

// pydantic's phrases, as a person would say them.
const PHRASES: [RegExp, string][] = [
  [/^Value error, /, ""],
  [/^Field required$/, "is needed"],
  [/^Input should be greater than or equal to (\S+)$/, "must be at least $1"],
  [/^Input should be less than or equal to (\S+)$/, "must be at most $1"],
  [/^Input should be greater than (\S+)$/, "must be more than $1"],
  [/^Input should be less than (\S+)$/, "must be less than $1"],
  [/^Input should be a valid (number|integer).*$/, "must be a $1"],
  [/^Input should be a finite number$/, "must be a number"],
  [/^List should have at least 1 item.*$/, "at least one is needed"],
  [/^String should have at least 1 character$/, "cannot be empty"],
  [/^Input should be '([^']+)' or '([^']+)'$/, "must be $1 or $2"],
];

export function fieldWords(name: string): string {
  return FIELD_WORDS[name] ?? name.replaceAll("_", " ");
}

function plain(message: string, field: string): string {
  let sentence = message.trim();
  for (const [pattern, words] of PHRASES) sentence = sentence.replace(pattern, words);
  for (const [wire, words] of Object.entries(FIELD_WORDS)) sentence = sentence.replaceAll(wire, words);
  // A pydantic phrase says what is wrong but not with what: name the field's last part.
  const last = field.split(".").at(-1) ?? "";
  const named = last !== "" && !/^\d+$/.test(last);
  if (named && /^(is needed|must |cannot )/.test(sentence)) return `${fieldWords(last)} ${sentence}`;
  if (named && sentence.startsWith("at least")) return `${fieldWords(last)}: ${sentence}`;
  return sentence;
}

/** Every refusal in a 422's sentence, each with the request path it names. */
export function refusalsOf(detail: string, field: string | null): Refusal[] {
  if (!detail.startsWith(VALIDATION_PREFIX)) return [{ field: (field ?? "").replace(/^body\.?/, ""), sentence: detail }];
  const body = detail.slice(VALIDATION_PREFIX.length);
  const matches = [...body.matchAll(LOCATION)];
  if (matches.length === 0) return [{ field: (field ?? "").replace(/^body\.?/, ""), sentence: body }];
  return matches.map((match, i) => {
    const start = (match.index ?? 0) + match[0].length;
    const end = matches[i + 1]?.index ?? body.length;
    const path = match[1].replace(/^body\.?/, "");
    return { field: path, sentence: plain(body.slice(start, end), path) };
  });
}

/** The refusals about `path` or inside it ("dumps.0" holds "dumps.0.truck_count"). */
export function refusalsAt(refusals: readonly Refusal[], path: string): Refusal[] {
  return refusals.filter((refusal) => refusal.field === path || refusal.field.startsWith(`${path}.`));
}

export interface NamedRows {
  goals: readonly string[];
  dumps: readonly string[];
  faces: readonly string[];
  fleet: readonly string[];
}

/**
 * A refusal that names no field but names a row ("face F1's toe ... is off the surveyed terrain", "goal g1 takes
 * from cut region C9"): the path of that row. The engine's sentences name rows by their ids.
 */
export function placeRefusal(refusal: Refusal, rows: NamedRows): Refusal {
  if (refusal.field !== "") return refusal;
  const words: [keyof NamedRows, RegExp][] = [
    ["faces", /\bfaces? ([^\s',]+)/],
    ["goals", /\bgoals? ([^\s',]+)/],
    ["dumps", /\b(?:dump point|truck stand|fill zone) ([^\s',]+)/],
    ["fleet", /\bmachine model ([^\s',]+)/],
  ];
  for (const [list, pattern] of words) {
    const id = pattern.exec(refusal.sentence)?.[1];
    const index = id === undefined ? -1 : rows[list].indexOf(id);
    if (index >= 0) return { ...refusal, field: `${list}.${index}` };
  }
  return refusal;
}

/** The refusals no field of the form shows (`shown` are the paths the form puts refusals beside). */
export function unplacedRefusals(refusals: readonly Refusal[], shown: readonly string[]): Refusal[] {
  return refusals.filter((refusal) => !shown.some((path) => refusal.field === path || refusal.field.startsWith(`${path}.`)));
}
