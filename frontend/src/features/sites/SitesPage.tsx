import { type FormEvent, useState } from "react";
import { Link, useNavigate } from "react-router";
import { ApiError } from "../../api/client";
import { useMe } from "../../api/useMe";
import { ErrorBanner } from "../../components/ErrorBanner";
import { useCreateSite, useSites } from "./useSites";

export function SitesPage() {
  const sites = useSites();
  const { canWrite } = useMe();
  return (
    <section>
      <h1>Sites</h1>
      {sites.error ? <ErrorBanner error={sites.error} what="The site list" /> : null}
      {sites.isPending ? <p>Loading the sites…</p> : null}
      {sites.data ? (
        sites.data.count === 0 ? (
          <p>No sites yet.</p>
        ) : (
          <ul className="site-list">
            {sites.data.data.map((site) => (
              <li key={site.id}>
                <Link to={`/sites/${site.id}`}>{site.name}</Link>
                <span className="muted"> · {site.crs_description}</span>
                <span className="muted">
                  {" "}
                  · terrain {site.terrain_file_id ? "yes" : "no"}, design {site.design_file_id ? "yes" : "no"}, material map{" "}
                  {site.material_file_id ? "yes" : "no"}
                </span>
              </li>
            ))}
          </ul>
        )
      ) : null}
      {canWrite ? <CreateSiteForm /> : null}
    </section>
  );
}

function CreateSiteForm() {
  const [name, setName] = useState("");
  const [notes, setNotes] = useState("");
  const [epsg, setEpsg] = useState("");
  const create = useCreateSite();
  const navigate = useNavigate();
  const fieldError = create.error instanceof ApiError ? create.error : null;

  function submit(event: FormEvent) {
    event.preventDefault();
    const crs = epsg.trim() === "" ? null : { epsg: Number(epsg) };
    create.mutate({ name, notes, crs }, { onSuccess: (site) => navigate(`/sites/${site.id}`) });
  }

  const errorFor = (field: string) =>
    fieldError && (fieldError.field === field || (field === "name" && !fieldError.field)) ? fieldError.message : null;

  return (
    <form className="card" onSubmit={submit} aria-labelledby="create-site-title">
      <h2 id="create-site-title">Create a site</h2>
      <label htmlFor="site-name">Name</label>
      <input id="site-name" value={name} onChange={(e) => setName(e.target.value)} required maxLength={200} />
      {errorFor("name") ? <p className="error" role="alert">{errorFor("name")}</p> : null}
      <label htmlFor="site-epsg">CRS (EPSG code of a projected CRS; empty for a local grid)</label>
      <input id="site-epsg" inputMode="numeric" value={epsg} onChange={(e) => setEpsg(e.target.value)} />
      {errorFor("crs") ? <p className="error" role="alert">{errorFor("crs")}</p> : null}
      <label htmlFor="site-notes">Notes</label>
      <textarea id="site-notes" value={notes} onChange={(e) => setNotes(e.target.value)} />
      <button type="submit" disabled={create.isPending}>
        Create site
      </button>
    </form>
  );
}
