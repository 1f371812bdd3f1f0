// Ask for a shift plan: everything a plan request takes (api_schemas/plan_request.py): goals per cut region and
// their dump points, the fleet with each model's rates, truck stands and fill zones, the dig faces on the map, the
// shift, money, weather and the planner's options. It starts from the site's latest plan's request, copied as it
// was asked, or on a new site from the proposed faces with a truck stand beside the first (decisions #761-#764).
import { useMutation, useQuery } from "@tanstack/react-query";
import { type FormEvent, useEffect, useMemo, useState } from "react";
import { useNavigate, useParams } from "react-router";
import { api, ApiError, type Schemas, unwrap } from "../../../api/client";
import { useCutFill, usePlanRequest, useProposedFaces, useRasters } from "../../../api/siteQueries";
import { useMe } from "../../../api/useMe";
import { type DraftDump, type DraftFace, freeId, newSiteDraft, truckStandBeside } from "../../../lib/planDraft";
import { placeRefusal, type Refusal, refusalsAt, refusalsOf, unplacedRefusals } from "../../../lib/refusals";
import { surveyedCentre, toMillimetre } from "../../../lib/sitePlacement";
import { DumpRows } from "./DumpRows";
import { FaceRows } from "./FaceRows";
import { Refusals } from "./fields";
import { FleetRows } from "./FleetRows";
import { GoalRows } from "./GoalRows";
import { type PlaceTarget, PlacementMap } from "./PlacementMap";
import { ShiftFields } from "./ShiftFields";

type Request = Schemas["PlanRequest"];
const SHOWN_FIELDS = ["name", "goals", "fleet", "dumps", "faces", "shift", "weather", "options"] as const;
const EMPTY: Request = { name: "shift plan", goals: [], fleet: [], dumps: [], faces: [], shift: {}, weather: {}, options: {} };

export function PlanFormPage() {
  const siteId = Number(useParams().siteId);
  const navigate = useNavigate();
  const { canWrite } = useMe();
  const site = useQuery({
    queryKey: ["site", siteId],
    queryFn: async () => unwrap(await api.GET("/api/v1/sites/{site_id}", { params: { path: { site_id: siteId } } })),
  });
  const hasDesign = Boolean(site.data?.terrain_file_id && site.data.design_file_id);
  const machines = useQuery({ queryKey: ["machines"], queryFn: async () => unwrap(await api.GET("/api/v1/machines")) });
  const cutFill = useCutFill(siteId, hasDesign);
  const rasters = useRasters(siteId, Boolean(site.data?.terrain_file_id));
  const proposals = useProposedFaces(siteId, hasDesign);
  const plans = useQuery({
    queryKey: ["plans", siteId],
    queryFn: async () => unwrap(await api.GET("/api/v1/sites/{site_id}/plans", { params: { path: { site_id: siteId } } })),
  });
  // The latest plan asked, whatever became of it: an infeasible one is the one a site manager wants to change.
  const latestId = plans.data?.data.at(-1)?.id ?? null;
  const latestRequest = usePlanRequest(latestId);

  const [draft, setDraft] = useState<Request>(EMPTY);
  const [started, setStarted] = useState(false);
  const [target, setTarget] = useState<PlaceTarget>("face:0");
  const machineIds = useMemo(() => (machines.data?.data ?? []).map((m) => m.id), [machines.data]);
  const grid = rasters.data ?? null;

  useEffect(() => {
    // A request that cannot be read (an older plan's, no longer valid) falls back to the new-site start.
    if (started || !plans.data || (latestId !== null && !latestRequest.data && !latestRequest.isError)) return;
    if (latestRequest.data) {
      setDraft({ ...latestRequest.data, name: `${latestRequest.data.name} (again)` });
      setStarted(true);
      return;
    }
    if (hasDesign && (!proposals.isFetched || !rasters.isFetched || !machines.data)) return;
    const fresh = newSiteDraft(proposals.data?.data ?? [], grid, machineIds[0] ?? "reference-midsize");
    setDraft({ ...EMPTY, ...fresh });
    setStarted(true);
  }, [started, plans.data, latestId, latestRequest.data, latestRequest.isError, hasDesign, proposals.isFetched, proposals.data, rasters.isFetched, grid, machines.data, machineIds]);

  const create = useMutation({
    mutationFn: async (body: Request) => unwrap(await api.POST("/api/v1/sites/{site_id}/plans", { params: { path: { site_id: siteId } }, body })),
    onSuccess: (plan) => navigate(`/sites/${siteId}/plans/${plan.id}`),
  });

  const faces = (draft.faces ?? []) as DraftFace[];
  const dumps = draft.dumps as DraftDump[];
  const refusals: Refusal[] = useMemo(() => {
    const error = create.error;
    if (!error) return [];
    const found = error instanceof ApiError ? refusalsOf(error.message, error.field) : [{ field: "", sentence: String(error) }];
    const rows = { goals: draft.goals.map((g) => g.goal_id), dumps: dumps.map((d) => d.dump_id), faces: faces.map((f) => f.face_id), fleet: draft.fleet.map((f) => f.machine_model) };
    return found.map((refusal) => placeRefusal(refusal, rows));
    // Placed against the rows as they were sent: a later edit does not move a sentence.
    // eslint-disable-next-line react-hooks/exhaustive-deps
  }, [create.error]);

  if (!canWrite) return <p role="alert">This key is read-only: it cannot ask for plans.</p>;
  const regions = (cutFill.data?.regions ?? []).filter((region) => region.kind === "cut");
  const change = (part: Partial<Request>) => setDraft({ ...draft, ...part });
  const centre = grid ? surveyedCentre(grid) : ([0, 0] as [number, number]);
  const firstFace = faces[0];
  // A new dump point stands beside the first face (on the survey where either side is), or by the terrain's centre.
  const near = firstFace ? { x_m: firstFace.x_m, y_m: firstFace.y_m, heading_rad: firstFace.heading_rad ?? Math.PI } : { x_m: centre[0], y_m: centre[1], heading_rad: Math.PI };
  const addDump = () => change({ dumps: [...dumps, truckStandBeside(freeId("T", dumps.map((d) => d.dump_id)), near, grid)] });
  const addFace = () => change({ faces: [...faces, { face_id: freeId("F", faces.map((f) => f.face_id)), x_m: toMillimetre(centre[0]), y_m: toMillimetre(centre[1]), heading_rad: null, region_id: null }] });
  const proposedFaces = (proposals.data?.data ?? []).filter((p) => p.x_m !== null && p.y_m !== null);

  function place(x: number, y: number) {
    const at = { x_m: toMillimetre(x), y_m: toMillimetre(y) };
    const [kind, index] = target.split(":");
    if (kind === "face") change({ faces: faces.map((f, i) => (i === Number(index) ? { ...f, ...at, heading_rad: null, region_id: null } : f)) });
    else if (kind === "dump") change({ dumps: dumps.map((d, i) => (i === Number(index) ? { ...d, ...at } : d)) });
    else if (target === "new-face") {
      change({ faces: [...faces, { face_id: freeId("F", faces.map((f) => f.face_id)), ...at, heading_rad: null, region_id: null }] });
      setTarget(`face:${faces.length}`);
    } else {
      const stand = { ...truckStandBeside(freeId("T", dumps.map((d) => d.dump_id)), { ...at, heading_rad: 0 }, null), ...at };
      change({ dumps: [...dumps, stand] });
      setTarget(`dump:${dumps.length}`);
    }
  }

  function submit(event: FormEvent) {
    event.preventDefault();
    create.mutate(draft);
  }

  return (
    <section>
      <h1>New shift plan</h1>
      <p className="help">
        {latestId !== null ? `Starts from plan ${latestId}'s request, as it was asked.` : "Starts from the faces the planner proposes, with a truck stand beside the first."} Positions are
        in the site's coordinates (metres).
      </p>
      <form className="card wide" onSubmit={submit}>
        <label htmlFor="plan-name">Name</label>
        <input id="plan-name" value={draft.name ?? ""} onChange={(e) => change({ name: e.target.value })} />
        <Refusals refusals={refusalsAt(refusals, "name")} />
        <GoalRows goals={draft.goals} onChange={(goals) => change({ goals })} regions={regions} dumpIds={dumps.map((d) => d.dump_id)} refusals={refusals} />
        <FleetRows fleet={draft.fleet} onChange={(fleet) => change({ fleet })} machineIds={machineIds} refusals={refusals} />
        <DumpRows dumps={dumps} onChange={(next) => change({ dumps: next })} refusals={refusals} onAdd={addDump} />
        <FaceRows
          faces={faces}
          onChange={(next) => change({ faces: next })}
          regionIds={regions.map((r) => r.region_id)}
          refusals={refusals}
          onAdd={addFace}
          onPropose={
            proposedFaces.length > 0
              ? () => change({ faces: proposedFaces.map((p) => ({ face_id: p.face_id, x_m: p.x_m ?? 0, y_m: p.y_m ?? 0, heading_rad: p.heading_rad, region_id: p.region_id })) })
              : null
          }
        />
        <PlacementMap rasters={grid} cutFill={cutFill.data ?? null} faces={faces} dumps={dumps} target={target} onTarget={setTarget} onPlace={place} />
        <ShiftFields
          shift={draft.shift ?? {}}
          weather={draft.weather ?? {}}
          options={draft.options ?? {}}
          soilClasses={grid?.soil_classes ?? []}
          onShift={(shift) => change({ shift })}
          onWeather={(weather) => change({ weather })}
          onOptions={(options) => change({ options })}
          refusals={refusals}
        />
        <Refusals refusals={unplacedRefusals(refusals, SHOWN_FIELDS)} testId="form-refusal" />
        <button type="submit" disabled={create.isPending || !started}>
          Make the plan
        </button>
      </form>
    </section>
  );
}
