// Dig faces: the proposed ones, or placed on the map; each a toe pose, its heading from the slope when left empty.
import { type DraftFace, updateRow } from "../../../lib/planDraft";
import { type Refusal, refusalsAt } from "../../../lib/refusals";
import { DEGREES_PER_RAD, degreesOf, NumberField, Refusals } from "./fields";

export function FaceRows({
  faces,
  onChange,
  regionIds,
  refusals,
  onPropose,
  onAdd,
}: {
  faces: DraftFace[];
  onChange: (faces: DraftFace[]) => void;
  regionIds: readonly string[];
  refusals: readonly Refusal[];
  onPropose: (() => void) | null;
  onAdd: () => void;
}) {
  const set = (i: number, change: Partial<DraftFace>) => onChange(updateRow(faces, i, change));
  return (
    <fieldset>
      <legend>Dig faces (the loader's toe pose; empty: one proposed per cut region)</legend>
      {faces.map((face, i) => (
        <div className="row" role="group" aria-label={`Face ${face.face_id}`} key={i}>
          <label>
            id <input required value={face.face_id} onChange={(e) => set(i, { face_id: e.target.value })} />
          </label>
          <NumberField label="x (m)" value={face.x_m} onChange={(v) => set(i, { x_m: v ?? Number.NaN })} />
          <NumberField label="y (m)" value={face.y_m} onChange={(v) => set(i, { y_m: v ?? Number.NaN })} />
          <NumberField
            label="heading (°, empty: uphill)"
            optional
            value={degreesOf(face.heading_rad)}
            onChange={(v) => set(i, { heading_rad: v === null ? null : v / DEGREES_PER_RAD })}
          />
          <label>
            region
            <select value={face.region_id ?? ""} onChange={(e) => set(i, { region_id: e.target.value === "" ? null : e.target.value })}>
              <option value="">nearest</option>
              {[...new Set([...(face.region_id ? [face.region_id] : []), ...regionIds])].map((id) => (
                <option key={id}>{id}</option>
              ))}
            </select>
          </label>
          <button type="button" onClick={() => onChange(faces.filter((_face, j) => j !== i))}>
            Remove face {face.face_id}
          </button>
          <Refusals refusals={refusalsAt(refusals, `faces.${i}`)} testId={`face-refusal-${i}`} />
        </div>
      ))}
      <button type="button" onClick={onAdd}>
        Add a face
      </button>
      {onPropose ? (
        <button type="button" onClick={onPropose}>
          Use the proposed faces
        </button>
      ) : null}
      <p className="help">A click on the map moves the face or dump point chosen under it, or places a new one.</p>
      <Refusals refusals={refusals.filter((r) => r.field === "faces")} />
    </fieldset>
  );
}
