import { Link, Outlet, useMatch, useNavigate } from "react-router";
import { forgetKey } from "../api/session";
import { useMe } from "../api/useMe";

const ROLE_NAMES = { admin: "admin", site_manager: "site manager", fleet: "fleet (read only)" } as const;

export function Layout() {
  const navigate = useNavigate();
  const me = useMe();
  // Inside a site, the nav also leads to that site's vehicles.
  const siteId = useMatch("/sites/:siteId/*")?.params.siteId;
  const inSite = siteId !== undefined && /^\d+$/.test(siteId);
  return (
    <>
      <a className="skip-link" href="#main">
        Skip to content
      </a>
      <header className="top-bar">
        <Link to="/sites" className="brand">
          <img src="/favicon.svg" alt="" width={24} height={24} /> Worksite Planner
        </Link>
        <nav aria-label="main">
          <Link to="/sites">Sites</Link>
          {inSite ? <Link to={`/sites/${siteId}/vehicles`}>Vehicles</Link> : null}
        </nav>
        <span className="role" data-testid="role">
          {me.data ? `Signed in: ${ROLE_NAMES[me.data.role]}` : ""}
        </span>
        <button
          type="button"
          onClick={() => {
            forgetKey();
            navigate("/signin");
          }}
        >
          Sign out
        </button>
      </header>
      <main id="main" tabIndex={-1}>
        <Outlet />
      </main>
    </>
  );
}
