// The upload wizard: terrain, material map and design surface, each with the options its formats take.
import { useMutation, useQueryClient } from "@tanstack/react-query";
import { type FormEvent, useState } from "react";
import { Link, useParams } from "react-router";
import { ApiError, authorizedFetch, type Schemas } from "../../api/client";
import { useMe } from "../../api/useMe";
import { FieldError, FormError } from "../../components/FieldError";
import { landXmlSurfaceNames } from "../../lib/landxml";
import { cutFillFacts, materialFacts, summaryNotes, surfaceFacts } from "../../lib/uploadSummary";

type Kind = "terrain" | "materials" | "design";

interface OptionField {
  name: string;
  label: string;
  help?: string;
  choices?: readonly string[];
}

const SURFACE_OPTIONS: OptionField[] = [
  { name: "linear_unit", label: "Linear unit, where the file does not say", choices: ["", "meter", "foot", "USSurveyFoot"] },
  { name: "crs", label: "CRS of the file, where it declares none", help: "EPSG:2278, ESRI:102696, … or site" },
  { name: "cell_size_m", label: "Cell size (m), for .csv/.npy height grids" },
  { name: "nodata", label: "No-data value, for grids" },
];

const STEPS: { kind: Kind; title: string; accept: string; help: string; options: OptionField[] }[] = [
  {
    kind: "terrain",
    title: "1. Terrain",
    accept: ".xml,.landxml,.stl,.obj,.ply,.glb,.asc,.tif,.tiff,.csv,.npy",
    help: "LandXML, a mesh (STL/OBJ/PLY/GLB), an ESRI ASCII grid, a GeoTIFF, or a .csv/.npy height grid.",
    options: SURFACE_OPTIONS,
  },
  {
    kind: "materials",
    title: "2. Material map",
    accept: ".geojson,.json,.csv,.npy",
    help: "GeoJSON polygons of soil classes, or a .csv/.npy grid of soil-class names.",
    options: [
      { name: "class_property", label: "GeoJSON: the property naming the soil class", help: "default soil_class" },
      { name: "class_mapping", label: "GeoJSON: file values to soil classes (JSON)", help: '{"t": "silty_sand", "wa": null}' },
      { name: "crs", label: "CRS of the file, where it declares none" },
      { name: "cell_size_m", label: "Grids: cell size (m)" },
      { name: "origin_x_m", label: "Grids: lower-left x (m)" },
      { name: "origin_y_m", label: "Grids: lower-left y (m)" },
    ],
  },
  {
    kind: "design",
    title: "3. Design surface",
    accept: ".xml,.landxml,.stl,.obj,.ply,.glb,.asc,.tif,.tiff,.csv,.npy",
    help: "The target surface, in any terrain format; it must overlap the terrain.",
    options: SURFACE_OPTIONS,
  },
];

export function UploadPage() {
  const siteId = Number(useParams().siteId);
  const { canWrite, data: me } = useMe();
  if (me && !canWrite) return <p role="alert">This key is read-only: it cannot upload files.</p>;
  return (
    <section>
      <h1>Upload site files</h1>
      <p>
        Files are checked completely before anything is kept; a refused file leaves nothing behind. <Link to={`/sites/${siteId}`}>Back to the site</Link>
      </p>
      {STEPS.map((step) => (
        <UploadStep key={step.kind} siteId={siteId} {...step} />
      ))}
    </section>
  );
}

function summaryLine(kind: Kind, file: Schemas["SiteFilePublic"]): string {
  const s = file.summary as Record<string, unknown>;
  if (kind === "materials") return materialFacts(s, 1).join(", ");
  return [...surfaceFacts(s), ...cutFillFacts(s), ...summaryNotes(s)].join(" · ");
}

function UploadStep({ siteId, kind, title, accept, help, options }: (typeof STEPS)[number] & { siteId: number }) {
  const [file, setFile] = useState<File | null>(null);
  const [values, setValues] = useState<Record<string, string>>({});
  const [surfaces, setSurfaces] = useState<string[]>([]);
  const queryClient = useQueryClient();
  const upload = useMutation({
    mutationFn: async () => {
      if (!file) throw new Error("choose a file first");
      const body = new FormData();
      body.append("file", file);
      for (const [name, value] of Object.entries(values)) if (value.trim() !== "") body.append(name, value.trim());
      const response = await authorizedFetch(`/api/v1/sites/${siteId}/${kind}`, { method: "POST", body });
      return (await response.json()) as Schemas["SiteFilePublic"];
    },
    onSuccess: () => {
      void queryClient.invalidateQueries({ queryKey: ["site", siteId] });
      void queryClient.invalidateQueries({ queryKey: ["site-files", siteId] });
      void queryClient.invalidateQueries({ queryKey: ["rasters", siteId] });
      void queryClient.invalidateQueries({ queryKey: ["cutfill", siteId] });
      void queryClient.invalidateQueries({ queryKey: ["sites"] });
    },
  });

  async function choose(chosen: File | null) {
    setFile(chosen);
    upload.reset();
    const names = chosen && /\.(xml|landxml)$/i.test(chosen.name) ? landXmlSurfaceNames(await chosen.text()) : [];
    setSurfaces(names);
    setValues((previous) => ({ ...previous, surface_name: names.length > 1 ? names[0] : "" }));
  }

  function submit(event: FormEvent) {
    event.preventDefault();
    upload.mutate();
  }

  const id = (name: string) => `${kind}-${name}`;
  const optionNamed = upload.error instanceof ApiError && options.some((option) => option.name === (upload.error as ApiError).field);
  const fieldNames = ["file", "surface_name", ...options.map((option) => option.name)];
  return (
    <form className="card" onSubmit={submit} aria-labelledby={id("title")} data-testid={`upload-${kind}`}>
      <h2 id={id("title")}>{title}</h2>
      <p className="help">{help}</p>
      <label htmlFor={id("file")}>File</label>
      <input id={id("file")} type="file" accept={accept} onChange={(event) => void choose(event.target.files?.[0] ?? null)} />
      <FieldError error={upload.error} field="file" />
      {surfaces.length > 1 ? (
        <>
          <label htmlFor={id("surface_name")}>This file holds {surfaces.length} surfaces: which is the {kind}?</label>
          <select
            id={id("surface_name")}
            value={values.surface_name ?? ""}
            onChange={(event) => setValues({ ...values, surface_name: event.target.value })}
          >
            {surfaces.map((name) => (
              <option key={name}>{name}</option>
            ))}
          </select>
        </>
      ) : null}
      <FieldError error={upload.error} field="surface_name" />
      <details open={optionNamed ? true : undefined}>
        <summary>Options</summary>
        {options.map((option) => (
          <div key={option.name}>
            <label htmlFor={id(option.name)}>{option.label}</label>
            {option.choices ? (
              <select id={id(option.name)} value={values[option.name] ?? ""} onChange={(e) => setValues({ ...values, [option.name]: e.target.value })}>
                {option.choices.map((choice) => (
                  <option key={choice} value={choice}>
                    {choice || "as the file says"}
                  </option>
                ))}
              </select>
            ) : (
              <input
                id={id(option.name)}
                value={values[option.name] ?? ""}
                placeholder={option.help}
                onChange={(e) => setValues({ ...values, [option.name]: e.target.value })}
              />
            )}
            <FieldError error={upload.error} field={option.name} />
          </div>
        ))}
      </details>
      <FormError error={upload.error} fields={fieldNames} />
      <button type="submit" disabled={!file || upload.isPending}>
        {upload.isPending ? "Checking the file…" : `Upload the ${kind === "materials" ? "material map" : kind}`}
      </button>
      {upload.data ? (
        <p className="ok" role="status" data-testid={`upload-${kind}-summary`}>
          Stored {upload.data.filename}: {summaryLine(kind, upload.data)}
        </p>
      ) : null}
    </form>
  );
}
