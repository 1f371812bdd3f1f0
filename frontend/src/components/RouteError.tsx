import { isRouteErrorResponse, Link, useRouteError } from "react-router";

export function RouteError() {
  const error = useRouteError();
  const text = isRouteErrorResponse(error) ? `${error.status} ${error.statusText}` : String(error);
  return (
    <main id="main">
      <h1>Something went wrong</h1>
      <p role="alert">{text}</p>
      <Link to="/sites">Back to the sites</Link>
    </main>
  );
}
