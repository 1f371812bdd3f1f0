// A cycle scenario from a form: machine, payload, material, the pile and the dump, picked on the map.
import { useMutation, useQuery } from "@tanstack/react-query";
import { type FormEvent, useEffect, useMemo, useState } from "react";
import { useNavigate, useParams } from "react-router";
import { api, type Schemas, unwrap } from "../../api/client";
import { useProposedFaces, useRasters } from "../../api/siteQueries";
import { useMe } from "../../api/useMe";
import { FieldError, FormError } from "../../components/FieldError";
import { MapCanvas } from "../../components/MapCanvas";
import { gridBitmap, pointLayer } from "../../components/mapLayers";
import { paintElevation, type Rgba } from "../../lib/colourScales";
import { type Extent, gridExtent } from "../../lib/mapView";
import { frameOfExtent } from "../../lib/siteFrame";
import { dumpBeside, surveyedCentre, toMillimetre } from "../../lib/sitePlacement";

const MATERIALS = ["gravel", "sand", "silty_sand", "clayey_sand", "lean_clay", "fat_clay"] as const;
const MOISTURES = ["dry", "moist", "wet", "saturated"] as const;
const DEGREES_PER_RAD = 180 / Math.PI;
type PickTarget = "pile" | "dump";
const DEFAULT_EXTENT: Extent = [-15, -19, 29, 15];

interface Pose {
  x_m: number;
  y_m: number;
  heading_deg: number;
}

export function ScenarioPage() {
  const siteId = Number(useParams().siteId);
  const navigate = useNavigate();
  const { canWrite } = useMe();
  const machines = useQuery({ queryKey: ["machines"], queryFn: async () => unwrap(await api.GET("/api/v1/machines")) });
  const site = useQuery({
    queryKey: ["site", siteId],
    queryFn: async () => unwrap(await api.GET("/api/v1/sites/{site_id}", { params: { path: { site_id: siteId } } })),
  });
  const rasters = useRasters(siteId, Boolean(site.data?.terrain_file_id));
  const proposals = useProposedFaces(siteId, Boolean(site.data?.terrain_file_id && site.data.design_file_id));
  // The report's scene (sec. 4.2.2): pile at (0, 0) facing -x, truck at (14, -4): a scenario that solves. On a
  // site with a terrain the poses start inside it instead (below).
  const [name, setName] = useState("my cycle");
  const [machine, setMachine] = useState("reference-midsize");
  const [payload_kg, setPayload] = useState(1500);
  const [material, setMaterial] = useState<string>("gravel");
  const [moisture, setMoisture] = useState<(typeof MOISTURES)[number]>("moist");
  const [pile, setPile] = useState<Pose>({ x_m: 0, y_m: 0, heading_deg: 180 });
  const [dump, setDump] = useState<Pose>({ x_m: 14, y_m: -4, heading_deg: 90 });
  const [pick, setPick] = useState<PickTarget>("pile");
  const [placed, setPlaced] = useState(false);

  // Inside the site: at the first proposed face with the dump beside it as the report's truck is beside its pile,
  // or at the surveyed centre of the terrain when the site has no design (decision #767). Once, before any edit.
  const settled =
    site.data !== undefined && (!site.data.terrain_file_id || (rasters.isFetched && (!site.data.design_file_id || proposals.isFetched)));
  useEffect(() => {
    if (placed || !settled) return;
    setPlaced(true);
    const grid = rasters.data;
    if (!grid) return;
    const face = proposals.data?.data.find((p) => p.x_m !== null && p.y_m !== null && p.heading_rad !== null);
    const [cx, cy] = surveyedCentre(grid);
    const toe = face ? { x_m: face.x_m ?? cx, y_m: face.y_m ?? cy, heading_rad: face.heading_rad ?? Math.PI } : { x_m: cx, y_m: cy, heading_rad: Math.PI };
    const truck = dumpBeside(toe, grid);
    const degrees = (rad: number) => Math.round(rad * DEGREES_PER_RAD * 10) / 10;
    setPile({ x_m: toMillimetre(toe.x_m), y_m: toMillimetre(toe.y_m), heading_deg: degrees(toe.heading_rad) });
    setDump({ x_m: toMillimetre(truck.x_m), y_m: toMillimetre(truck.y_m), heading_deg: degrees(truck.heading_rad) });
  }, [placed, settled, rasters.data, proposals.data]);

  const create = useMutation({
    mutationFn: async () => {
      const document: Schemas["CycleScenario"] = {
        kind: "cycle",
        name,
        machine,
        payload_kg,
        material,
        moisture,
        pile: { profile: "parabola", x_m: pile.x_m, y_m: pile.y_m, heading_rad: pile.heading_deg / DEGREES_PER_RAD },
        dump: { x_m: dump.x_m, y_m: dump.y_m, heading_rad: dump.heading_deg / DEGREES_PER_RAD, lift_cylinder_m: 0.8 },
      };
      return unwrap(await api.POST("/api/v1/sites/{site_id}/scenarios", { params: { path: { site_id: siteId } }, body: document }));
    },
  });
  const run = useMutation({
    mutationFn: async (scenarioId: number) => unwrap(await api.POST("/api/v1/jobs", { body: { scenario_id: scenarioId } })),
    onSuccess: (job) => navigate(`/sites/${siteId}/jobs/${job.id}`),
  });

  // The terrain's extent, or the report's scene around the default poses: fixed, so a pick does not refit the view.
  const extent = rasters.data ? gridExtent(rasters.data) : DEFAULT_EXTENT;
  // eslint-disable-next-line react-hooks/exhaustive-deps
  const frame = useMemo(() => frameOfExtent(extent), [extent.join(",")]);
  const elevation = useMemo(() => {
    const grid = rasters.data;
    const pixels = grid ? paintElevation(grid) : null;
    return grid && pixels ? gridBitmap("elevation", frame, grid, pixels) : null;
  }, [rasters.data, frame]);
  const poses = pointLayer<{ position: [number, number]; colour: Rgba }>(
    "poses",
    frame,
    [
      { position: [pile.x_m, pile.y_m], colour: [120, 72, 0, 255] },
      { position: [dump.x_m, dump.y_m], colour: [20, 20, 20, 255] },
    ],
    (item) => item.position,
    (item) => item.colour,
    8,
  );
  if (!canWrite) return <p role="alert">This key is read-only: it cannot create or run scenarios.</p>;

  function submit(event: FormEvent) {
    event.preventDefault();
    create.mutate(undefined, { onSuccess: (scenario) => run.mutate(scenario.id) });
  }

  const number = (value: string) => (value.trim() === "" ? Number.NaN : Number(value));
  const poseFields = (label: string, key: string, pose: Pose, set: (pose: Pose) => void) => (
    <fieldset>
      <legend>{label}</legend>
      <label htmlFor={`${key}-x`}>x (m)</label>
      <input id={`${key}-x`} type="number" step="any" value={pose.x_m} onChange={(e) => set({ ...pose, x_m: number(e.target.value) })} />
      <label htmlFor={`${key}-y`}>y (m)</label>
      <input id={`${key}-y`} type="number" step="any" value={pose.y_m} onChange={(e) => set({ ...pose, y_m: number(e.target.value) })} />
      <label htmlFor={`${key}-heading`}>heading (degrees from +x, anticlockwise)</label>
      <input
        id={`${key}-heading`}
        type="number"
        step="any"
        value={pose.heading_deg}
        onChange={(e) => set({ ...pose, heading_deg: number(e.target.value) })}
      />
      <FieldError error={create.error} field={key} />
    </fieldset>
  );

  return (
    <section>
      <h1>New cycle scenario</h1>
      <form className="card scenario-form" onSubmit={submit}>
        <label htmlFor="scenario-name">Name</label>
        <input id="scenario-name" value={name} onChange={(e) => setName(e.target.value)} required />
        <FieldError error={create.error} field="name" />
        <label htmlFor="scenario-machine">Machine</label>
        <select id="scenario-machine" value={machine} onChange={(e) => setMachine(e.target.value)}>
          {(machines.data?.data ?? [{ id: machine, description: machine }]).map((m) => (
            <option key={m.id} value={m.id}>
              {m.id}: {m.description}
            </option>
          ))}
        </select>
        <FieldError error={create.error} field="machine" />
        <label htmlFor="scenario-payload">Payload (kg)</label>
        <input id="scenario-payload" type="number" step="50" value={payload_kg} onChange={(e) => setPayload(number(e.target.value))} />
        <FieldError error={create.error} field="payload_kg" />
        <label htmlFor="scenario-material">Material</label>
        <select id="scenario-material" value={material} onChange={(e) => setMaterial(e.target.value)}>
          {MATERIALS.map((m) => (
            <option key={m} value={m}>
              {m.replaceAll("_", " ")}
            </option>
          ))}
        </select>
        <label htmlFor="scenario-moisture">Moisture</label>
        <select id="scenario-moisture" value={moisture} onChange={(e) => setMoisture(e.target.value as (typeof MOISTURES)[number])}>
          {MOISTURES.map((m) => (
            <option key={m}>{m}</option>
          ))}
        </select>
        {poseFields("Pile (the toe of the face, facing into it)", "pile", pile, setPile)}
        {poseFields("Dump (the truck's side, the loader's pose there)", "dump", dump, setDump)}
        <fieldset>
          <legend>A click on the map sets</legend>
          {(["pile", "dump"] as const).map((target) => (
            <label key={target} className="toggle">
              <input type="radio" name="pick" checked={pick === target} onChange={() => setPick(target)} /> the {target}
            </label>
          ))}
        </fieldset>
        <FormError error={create.error ?? run.error} fields={["name", "machine", "payload_kg", "pile", "dump"]} />
        <button type="submit" disabled={create.isPending || run.isPending}>
          Save and run
        </button>
      </form>
      <MapCanvas
        label="Pick the pile and dump on the site map"
        layers={elevation ? [elevation, poses] : [poses]}
        extent={extent}
        frame={frame}
        height_px={360}
        onPick={(x_m, y_m) => {
          const rounded = { x_m: Math.round(x_m * 10) / 10, y_m: Math.round(y_m * 10) / 10 };
          if (pick === "pile") setPile({ ...pile, ...rounded });
          else setDump({ ...dump, ...rounded });
        }}
      />
    </section>
  );
}
