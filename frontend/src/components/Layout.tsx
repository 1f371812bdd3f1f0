import { Link, Outlet, useNavigate } from "react-router";
import { forgetKey } from "../api/session";
import { useMe } from "../api/useMe";

const ROLE_NAMES = { admin: "admin", site_manager: "site manager", fleet: "fleet (read only)" } as const;

export function Layout() {
  const navigate = useNavigate();
  const me = useMe();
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
