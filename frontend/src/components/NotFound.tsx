import { Link } from "react-router";

/** What a page shows for a missing resource, or one this key may not see: the service says 404 for both. */
export function NotFound({ what }: { what: string }) {
  return (
    <section className="not-found" data-testid="not-found">
      <h1>Not found</h1>
      <p>{what} was not found, or this key may not see it.</p>
      <Link to="/sites">Back to the sites</Link>
    </section>
  );
}

export function NotFoundPage() {
  return <NotFound what="This page" />;
}
