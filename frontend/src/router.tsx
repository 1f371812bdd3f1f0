// Client routes. Each page is its own chunk (lazy), so the sign-in page never loads the maps or ECharts.
import { createBrowserRouter, Navigate, redirect } from "react-router";
import { storedKey } from "./api/session";
import { Layout } from "./components/Layout";
import { RouteError } from "./components/RouteError";

function requireKey({ request }: { request: Request }): null | Response {
  if (storedKey()) return null;
  const next = new URL(request.url).pathname;
  return redirect(`/signin?next=${encodeURIComponent(next)}`);
}

export const router = createBrowserRouter([
  {
    path: "/signin",
    HydrateFallback: () => <p>Loading…</p>,
    lazy: () => import("./features/signin/SignInPage").then((m) => ({ Component: m.SignInPage })),
  },
  {
    path: "/",
    Component: Layout,
    loader: requireKey,
    ErrorBoundary: RouteError,
    HydrateFallback: () => <p>Loading…</p>,
    children: [
      // A leaf route needs something to render, or React Router warns on "/" (the loader redirects first).
      { index: true, loader: () => redirect("/sites"), Component: () => <Navigate to="/sites" replace /> },
      { path: "sites", lazy: () => import("./features/sites/SitesPage").then((m) => ({ Component: m.SitesPage })) },
      { path: "sites/:siteId", lazy: () => import("./routes/SiteRoute").then((m) => ({ Component: m.SiteRoute })) },
      {
        path: "sites/:siteId/upload",
        lazy: () => import("./features/uploads/UploadPage").then((m) => ({ Component: m.UploadPage })),
      },
      {
        path: "sites/:siteId/scenarios/new",
        lazy: () => import("./features/jobs/ScenarioPage").then((m) => ({ Component: m.ScenarioPage })),
      },
      {
        path: "sites/:siteId/jobs/:jobId",
        lazy: () => import("./features/jobs/JobPage").then((m) => ({ Component: m.JobPage })),
      },
      {
        path: "sites/:siteId/results/:jobId",
        lazy: () => import("./features/results/ResultPage").then((m) => ({ Component: m.ResultPage })),
      },
      {
        path: "sites/:siteId/plans/new",
        lazy: () => import("./features/plans/form/PlanFormPage").then((m) => ({ Component: m.PlanFormPage })),
      },
      {
        path: "sites/:siteId/plans/:planId",
        lazy: () => import("./features/plans/PlanPage").then((m) => ({ Component: m.PlanPage })),
      },
      {
        path: "sites/:siteId/vehicles",
        lazy: () => import("./features/vehicles/VehiclesPage").then((m) => ({ Component: m.VehiclesPage })),
      },
      { path: "*", lazy: () => import("./components/NotFound").then((m) => ({ Component: m.NotFoundPage })) },
    ],
  },
]);
