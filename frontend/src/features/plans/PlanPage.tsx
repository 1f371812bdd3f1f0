export function PlanPage() { return <p>Coming.</p>; }
